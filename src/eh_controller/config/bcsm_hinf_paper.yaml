# bcsm-hinf, preset 'paper': the published gains and law of Loukianov et al. 2009, Sec. IV, as read in
# shared/paper/NOTES.md ("sequential" reading of the interleaved table, the most plausible one):
#   m01+k01 = 133.33, k1 = 490.83, k2 = 38, m03+k03 = 0.423, k3+m3 = 420.91, u0 = 6.5e+7, l1 = 10,
#   gamma1 = 0.1 (or 1), gamma3 = 119.22 or 7.63 (the gammas are not needed: the gains are given).
# The other plausible reading (adjacent pairs: k1 = 38, k3+m3 = 6.5e+7, u0 = 1, ...) gives |u| near 1e-10,
# physically meaningless, so it is not shipped. The law is the published one, u = -u0/b4(x) sign(z^4),
# eq. (32), evaluated once per 1 ms period: it does not track at 1 kHz (docs/controller.md measures it);
# override law.kind=discrete to run the published gains with the 1 kHz law.
u_max: 0.02             # [-] bound |u| <= u_max (not published: the paper bounds u by u0/b4(x) < u0)
integral: true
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
block1:                 # unused with gain_source explicit
  m01: 0.0
  eps1: 1.0
  gamma1: 0.1
  q01: 0.0
  q1: 0.0
  q2: 0.0
block3:                 # unused with gain_source explicit
  m03: 0.0
  m3: 0.0
  eps3: 1.0
  gamma3: 119.22
  q03: 0.0
  q3: 0.0
gains:
  K01: 133.33           # [1/s^3] m01 + k01
  k1: 490.83            # [1/s^2]
  k2: 38.0              # [1/s]
  K03: 0.423            # [1/s^2] m03 + k03
  K3: 420.91            # [1/s]   k3 + m3
law:
  kind: sampled-sign    # eq. (32) as published, sampled at 1 kHz
  u0: 6.5e+7
  observer_gain: 10.0   # [1/s] l1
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
