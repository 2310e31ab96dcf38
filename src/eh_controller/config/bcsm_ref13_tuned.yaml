# bcsm-ref13, preset 'tuned': the block-control sliding-mode design of the paper's ref. [13]
# (Avila, Loukianov, Sanchez, ACC 2004): the same block transformation without the integral blocks
# z01, z03 and without H-infinity, high gains by pole placement, the same 1 kHz law on z4 as bcsm-hinf
# (so the comparison isolates the integral blocks and the Riccati gains).
# Tuning: grid over block 1 double pole w1 (k1 = w1^2 - ks/m, k2 = 2 w1 - bd/m) and block 3 pole w3
# (K3 = w3), 25 candidates; score = the worst of the RMS error on the nominal plant and on four hard
# corners of the robustness box (20 s Chen run, paper's disturbance), candidates with control variation
# above 0.5 /s (chattering) ranked last:
# python -m eh_bringup.bench.controller --tune (docs/controller.md).
u_max: 0.02
integral: false
gain_source: explicit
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
block1:
  m01: 0.0
  eps1: 1.0
  gamma1: 0.1
  q01: 0.0
  q1: 0.0
  q2: 0.0
block3:
  m03: 0.0
  m3: 0.0
  eps3: 1.0
  gamma3: 1.0
  q03: 0.0
  q3: 0.0
gains:
  K01: 0.0
  k1: 121832.9          # w1 = 350 rad/s
  k2: 687.08
  K03: 0.0
  K3: 200.0             # w3 = 200 rad/s
law:
  kind: discrete
  u0: 6.5e+7
  observer_gain: 10.0
  contraction: 0.0
  spool_lead: 0.0
  pressure_observer_bandwidth: 0.0  # [rad/s] off
  pressure_noise: 0.0    # [Pa] std of the x3 reading error (0: clean; sensors lower the estimate's bandwidth)
  pressure_estimate_noise: 1.0e+7  # [Pa/s] wd <= T (this / pressure_noise)^2
  pressure_floor: 1.0e+5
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
