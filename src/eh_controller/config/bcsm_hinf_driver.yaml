# bcsm-hinf, preset 'driver': the Sec. III law designed for a hardware driver in its own process, whose
# read-update-write cycle applies each command at the next period boundary (one period of command delay,
# with jitter). delay.periods = 1: the law predicts the state one period ahead over the pending command
# with the design model (8), the servovalve (6) and the measured load estimates, and answers that state
# and the reference at that instant (core/delay.py). Offline (python -m eh_bringup.bench delay, 20 s):
# 0.061 mm RMS with every command one period late ('tuned': 0.174, 'realtime': 0.195), 0.065 mm with
# 0, 1 or 2 periods at random. See docs/controller.md ("A law for a driver's delay").
# Every key is required; unknown keys are rejected. SI units.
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
# Weights: the tuned family (w1, w3, wd) ranked with this law by the tuned preset's rule (worst RMS of
# the nominal plant and the four hard corners, each with every command one period late and with 0-2
# periods at random; candidates with control variation above 0.5 /s last), see docs/controller.md.
block1:                 # (17): Q1 = C1'C1 + eps1 I + diag(q01, q1, q2), xi1 = (z01, z1, z2)
  m01: 0.0              # [1/s^3]
  eps1: 1.0
  gamma1: 0.1           # attainable level is 1/m = 0.0417 (B11 = B12 / m)
  q01: 1.2975e+14        # ~ w1^6 with w1 = 225 rad/s ('tuned': 300)
  q1: 2.5629e+8          # ~ 0.1 w1^4
  q2: 506.25            # ~ 0.01 w1^2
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
  pressure_observer_bandwidth: 1000.0  # [rad/s] estimate of the pressure-equation error ('tuned': 3000)
  pressure_noise: 0.0    # [Pa] std of the x3 reading error (0: clean; sensors lower the estimate's bandwidth)
  pressure_estimate_noise: 1.0e+7  # [Pa/s] wd <= T (this / pressure_noise)^2
  pressure_floor: 1.0e+5 # [Pa]
delay:                  # known command delay (a driver in its own process): 0 = none, the plain law
  periods: 1            # [periods] the driver applies each command at the next period boundary
  velocity_observer_bandwidth: 1000.0  # [rad/s] estimate of the unknown force w/m for the prediction
  valve: second-order   # valve of the prediction: second-order (6) | first-order (7), the rig's
  valve_an: 2.5676e+5    # [1/s^2] servovalve eq. (6) of the prediction (the simulation plant's)
  valve_bn: 625.29      # [1/s]
  valve_cn: 2.4315e+5    # [1/s^2]
velocity:               # x2 when the piston velocity is not measured (docs/controller.md, sensors)
  source: observer      # observer (design model (8), x1 and x3) | levant (differentiator) | measured
  always: false         # true: estimate x2 even when it is published (a noisy tachometer)
  observer_bandwidth: 600.0   # [rad/s] observer poles
  levant_lipschitz: 2000.0    # [m/s^3] levant: bound on the third derivative of x1
