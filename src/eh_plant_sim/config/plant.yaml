# Default configuration of the electrohydraulic actuator simulation
# (Loukianov et al. 2009, Sec. II and IV; values as read in shared/paper/NOTES.md).
# SI units. Every key is required; unknown keys are rejected.
# Note: PyYAML reads exponents only with a dot and a signed exponent (1.0e+7).
plant:
  mass: 24.0                      # m [kg]
  spring_stiffness: 16010.0       # ks [N/m] (medium confidence; one public model file has 1610)
  viscous_damping: 310.0          # bd [N/(m/s)]
  supply_pressure: 1.03e+7        # Ps [Pa]
  piston_area: 3.26e-4            # La [m^2]
  alpha: 1.51e+10                 # [N/m^3]
  beta: 1.0                       # [1/s] (medium-high confidence; digit lost in the text)
  gamma: 7.28e+8                  # [sqrt(kg)/(m s^2 sqrt(m))]
  valve_gain: 0.947               # Ka [-]
  valve_time_constant: 0.0017     # tau [s], design model eq. (8)
  valve_an: 2.5676e+5             # an [1/s^2], simulation servovalve eq. (6)
  valve_bn: 6.2529e+2             # bn [1/s]
  valve_cn: 2.4315e+5             # cn [1/s^2]
disturbance:
  # w(x2, t) = M(t) + Fr(x2), M(t) = load_offset + load_scale load_amplitude sin(load_frequency t)
  load_enabled: true
  load_offset: 1500.0             # [N]
  load_amplitude: 240.0           # [N]
  load_frequency: 12.0            # [rad/s]
  load_scale: 1.0                 # [-] factor on the sinusoidal amplitude
  # Fr(x2) of eq. (46): Karnopp stick band plus Stribeck decay
  friction_enabled: true
  static_friction: 225.0          # [N]
  coulomb_friction: 100.0         # [N]
  stribeck_velocity: 0.013        # [m/s] (low-medium confidence)
  stick_velocity: 0.01            # [m/s] half-width of the stick band
  friction_sample_time: 1.0e-4    # delta [s] of the velocity increment
  friction_scale: 1.0             # [-] factor on the whole friction force
control_period: 0.001             # [s] zero-order hold of the input
substeps: 10                      # RK4 sub-steps per control period (h = 0.1 ms)
initial_state: [0.0, 0.0, 0.0, 0.0, 0.0]   # x1 [m], x2 [m/s], x3 [Pa], x4 [m], x5 [m/s]
