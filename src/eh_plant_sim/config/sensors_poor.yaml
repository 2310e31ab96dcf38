# Sensor preset 'poor': a cheap or badly wired rig (analogue position sensor on a 12-bit ADC,
# noisy pressure lines, a noisy spool signal), about 4x the rig's noise. SI units; every key is
# required. Sources and the reasoning in docs/controller.md, "Sensors and estimation".
piston_position_noise: 1.0e-5  # [m]
piston_velocity_noise: 2.0e-2  # [m/s] (if a velocity sensor is fitted)
load_pressure_noise: 1.0e+5    # [Pa]
spool_position_noise: 1.0e-4   # [m]
piston_position_step: 1.0e-5   # [m]
piston_velocity_step: 0.0      # [m/s]
load_pressure_step: 2000.0     # [Pa]
spool_position_step: 2.0e-5    # [m]
seed: 0
