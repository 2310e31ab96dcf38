# Sensor preset 'ideal': every published value is the true state (no noise, no quantisation).
# Fields of eh_plant_sim.sensors.SensorModel, SI units; every key is required.
piston_position_noise: 0.0     # [m] std of the x1 noise
piston_velocity_noise: 0.0     # [m/s]
load_pressure_noise: 0.0       # [Pa]
spool_position_noise: 0.0      # [m]
piston_position_step: 0.0      # [m] quantisation (0: none)
piston_velocity_step: 0.0      # [m/s]
load_pressure_step: 0.0        # [Pa]
spool_position_step: 0.0       # [m]
seed: 0
