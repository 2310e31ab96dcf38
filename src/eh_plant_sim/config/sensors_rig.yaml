# Sensor preset 'rig': datasheet-typical figures of the sensors a cylinder rig has
# (sources in docs/controller.md, "Sensors and estimation"). SI units; every key is required.
# A rig usually has no velocity sensor: run the simulator with publish_piston_velocity: false
# (eh-sim: --no-velocity); the x2 figures are a tachometer's, for when one is fitted.
piston_position_noise: 2.5e-6  # [m] magnetostrictive sensor, SSI: repeatability 2.5 um taken as 1 std
piston_velocity_noise: 5.0e-3  # [m/s] a velocity transducer at 1 % of 0.5 m/s (if fitted)
load_pressure_noise: 3.5e+4    # [Pa] two transducers, 0.1 % of a 250 bar span each, differenced
spool_position_noise: 2.0e-5   # [m] spool LVDT output, 0.1 % of the +-20 mm range of x4
piston_position_step: 2.0e-6   # [m] SSI resolution 2 um
piston_velocity_step: 0.0      # [m/s]
load_pressure_step: 400.0      # [Pa] 16-bit ADC over 250 bar (381 Pa)
spool_position_step: 1.0e-5    # [m] 12-bit ADC over +-20 mm
seed: 0
