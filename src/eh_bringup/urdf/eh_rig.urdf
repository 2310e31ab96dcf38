<?xml version="1.0"?>
<!--
  The EH rig of Loukianov et al. 2009: a double-acting cylinder (piston area La = 3.26e-4 m^2, supply
  Ps = 10.3 MPa) whose piston x1 is the prismatic joint `piston`, 0 at mid-stroke.

  The paper publishes no stroke; it scales the Chen reference (eq. 10) by 0.002 "to fit the actuator
  stroke". Measured on that reference (eh_reference.core.measure.sample_chen, 600 s after its warm-up):
  |r| <= 52.8 mm and |r'| <= 1.32 m/s over 10 minutes (42 mm and 0.87 m/s in a typical 5 s window,
  shared/paper/NOTES.md). So a 150 mm stroke cylinder, centred:
  - limit lower/upper -/+75 mm: the end caps (the simulator's end stops);
  - safety_controller soft limits -/+70 mm: the controller keeps the piston inside them; its reference
    shaping leaves every reference within -/+55 mm untouched (the 10-minute Chen record included);
  - limit velocity 2.0 m/s: above the reference's 1.32 m/s record with margin for the tracking error;
  - limit effort 3350 N: La Ps = 3358 N, the largest pressure force;
  - k_position 20 1/s (braking and holding at a 50 ms time constant), k_velocity 0.005 per m/s (about
    0.7 of the valve's inverse flow gain, 1 / 146 m/s per unit u: docs/controller.md, "The envelope").
  eh_msgs_py.robot_description.JointLimits has the same numbers as its defaults (a test checks it).
-->
<robot name="eh_rig">
  <link name="cylinder"/>
  <link name="piston_rod"/>
  <joint name="piston" type="prismatic">
    <parent link="cylinder"/>
    <child link="piston_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.075" upper="0.075" velocity="2.0" effort="3350"/>
    <safety_controller soft_lower_limit="-0.070" soft_upper_limit="0.070" k_position="20" k_velocity="0.005"/>
  </joint>
</robot>
