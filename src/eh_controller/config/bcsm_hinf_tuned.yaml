# bcsm-hinf, preset 'tuned': integral block control + H-infinity + sliding mode (Sec. III),
# gains from the Riccati equations (17) and (26), the 1 kHz discrete-time law on z4.
# Every key is required; unknown keys are rejected. SI units. See docs/controller.md.
u_max: 0.02             # [-] bound |u| <= u_max (the 20 s Chen run needs |u| up to about 0.0104)
integral: true
gain_source: riccati
model:                 # the controller's nominal design model, eq. (8): its belief, not the plant
  m: 24.0               # [kg]
  ks: 16010.0           # [N/m]  the paper prints "16 010" (one public model file has 1610)
  bd: 310.0             # [N/(m/s)]
  La: 3.26e-4           # [m^2]
  alpha: 1.51e+10        # [N/m^3]
  beta: 1.0             # [1/s]  digit lost in the extracted text; 1 as in the public model files
  gamma: 7.28e+8         # [sqrt(kg)/(m s^2 sqrt(m))]
  Ps: 1.03e+7            # [Pa]
  Ka: 0.947             # [-]
  tau: 0.0017           # [s]
# Weights: chosen by python -m eh_bringup.bench.controller --tune (worst of nominal and hard-corner RMS,
# chattering candidates last), see docs/controller.md.
block1:                 # (17): Q1 = C1'C1 + eps1 I + diag(q01, q1, q2), xi1 = (z01, z1, z2)
  m01: 0.0              # [1/s^3]
  eps1: 1.0
  gamma1: 0.1           # attainable level is 1/m = 0.0417 (B11 = B12 / m)
  q01: 7.29e+14          # ~ w1^6 with w1 = 300 rad/s
  q1: 8.1e+8             # ~ 0.1 w1^4
  q2: 900.0             # ~ 0.01 w1^2
block3:                 # (26): Q3 = C3'C3 + eps3 I + diag(q03, q3), xi3 = (z03, z3)
  m03: 0.0              # [1/s^2]
  m3: 0.0               # [1/s]
  eps3: 1.0
  gamma3: 50.0          # attainable level is k2/m (about 29 with block 1 above)
  q03: 6.25e+6           # ~ w3^4 with w3 = 50 rad/s
  q3: 2500.0            # ~ w3^2
gains:                  # unused with gain_source riccati
  K01: 0.0
  k1: 0.0
  k2: 0.0
  K03: 0.0
  K3: 1.0
law:
  kind: discrete        # discrete-time equivalent control on z4 through the observer, saturated at u_max
  u0: 6.5e+7             # used by kind sampled-sign only
  observer_gain: 10.0   # [1/s] l1 of the Sec. IV observer (the paper's value)
  contraction: 0.0      # z4[k+1] = contraction z4[k] on the observer (deadbeat)
  spool_lead: 0.0       # [s]
  pressure_observer_bandwidth: 3000.0  # [rad/s] estimate of the pressure-equation error (departure)
  pressure_noise: 0.0    # [Pa] std of the x3 reading error (0: clean; sensors lower the estimate's bandwidth)
  pressure_estimate_noise: 1.0e+7  # [Pa/s] wd <= T (this / pressure_noise)^2
  pressure_floor: 1.0e+5 # [Pa]
delay:                  # known command delay (a driver in its own process): 0 = none, the plain law
  periods: 0            # [periods]
  velocity_observer_bandwidth: 0.0  # [rad/s] used by the prediction only
  valve: second-order   # valve of the prediction: second-order (6) | first-order (7), the rig's
  valve_an: 2.5676e+5    # [1/s^2] servovalve eq. (6) of the prediction (the simulation plant's)
  valve_bn: 625.29      # [1/s]
  valve_cn: 2.4315e+5    # [1/s^2]
velocity:               # x2 when the piston velocity is not measured (docs/controller.md, sensors)
  source: observer      # observer (design model (8), x1 and x3) | levant (differentiator) | measured
  always: false         # true: estimate x2 even when it is published (a noisy tachometer)
  observer_bandwidth: 600.0   # [rad/s] observer poles
  levant_lipschitz: 2000.0    # [m/s^3] levant: bound on the third derivative of x1
