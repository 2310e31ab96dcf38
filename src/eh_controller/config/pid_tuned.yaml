# pid, preset 'tuned': PID on the position error with reference-velocity feedforward,
# u = kff r' + kp (r - x1) + ki int(r - x1) + kd (r' - x2), |u| <= u_max, conditional-integration anti-windup.
# Tuning: grid over (kff, kp, ki, kd), 144 candidates; score = the worse of the RMS error on the nominal plant
# and on the hardest corner of the robustness box (20 s Chen run, paper's disturbance):
# python -m eh_bringup.bench.controller --tune (docs/controller.md).
u_max: 0.02             # [-]
kp: 0.6                 # [1/m]
ki: 30.0                # [1/(m s)]
kd: 0.003               # [s/m]
kff: 0.006              # [s/m]
