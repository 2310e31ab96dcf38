# pid, preset 'tuned': PID on the position error with reference-velocity feedforward,
# u = kff r' + kp (r - x1) + ki int(r - x1) + kd (r' - x2), |u| <= u_max, conditional-integration anti-windup.
# Tuning: grid over (kff, kp, ki, kd), 144 candidates; score = the worst of the RMS error on the nominal plant
# and on four hard corners of the robustness box (20 s Chen run, paper's disturbance), candidates with
# control variation above 0.5 /s (chattering) ranked last:
# python -m eh_bringup.bench.controller --tune (docs/controller.md).
u_max: 0.02             # [-]
kp: 1.0                 # [1/m]
ki: 30.0                # [1/(m s)]
kd: 0.003               # [s/m]
kff: 0.010              # [s/m]
velocity:               # x2 when the piston velocity is not measured (docs/controller.md, sensors)
  source: observer      # observer (design model (8), x1 and x3) | levant (differentiator) | measured
  always: false         # true: estimate x2 even when it is published (a noisy tachometer)
  observer_bandwidth: 600.0   # [rad/s] observer poles
  levant_lipschitz: 2000.0    # [m/s^3] levant: bound on the third derivative of x1
