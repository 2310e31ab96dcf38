# pid, preset 'tuned': PID on the position error with reference-velocity feedforward,
# u = kff r' + kp (r - x1) + ki int(r - x1) + kd (r' - x2), |u| <= u_max, conditional-integration anti-windup.
# Tuning: grid then coordinate search on (kff, kp, ki, kd), best RMS error on the 20 s Chen run with the
# paper's disturbance: python -m eh_bringup.bench.controller --tune (docs/controller.md).
u_max: 0.02             # [-]
kp: 1.0                 # [1/m]
ki: 100.0               # [1/(m s)]
kd: 0.0                 # [s/m]
kff: 0.008              # [s/m]
