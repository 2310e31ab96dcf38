# Reference generator (eh_reference.core.ReferenceConfig). SI units.
# Every key is required; unknown keys are rejected.
kind: chen              # chen | hold | step | sine | multisine | excitation
offset: 0.0             # [m] added to every profile
blend_time: 1.0         # [s] engagement blend from the start position (0: none)
# Chen attractor, eq. (10), unscaled units; the reference is offset + chen_scale * r
chen_a: 35.0            # [1/s]
chen_b: 3.0             # [1/s]
chen_c: 28.0            # [1/s]
chen_scale: 0.002       # [m per attractor unit]
chen_seed: [-10.0, 0.0, 37.0]   # (r, y, z) where the warm-up starts
chen_warm_up_time: 20.0 # [s] integration before the reference starts
chen_step: 1.0e-4       # [s] internal RK4 step
# sine
amplitude: 0.01         # [m]
frequency: 1.0          # [Hz]
phase: 0.0              # [rad]
# step (C4-smooth rise)
step_size: 0.01         # [m]
step_time: 0.5          # [s] after the start time
step_rise_time: 0.05    # [s]
# multisine: one entry per component
multisine_frequencies: [0.5, 1.3, 2.9]     # [Hz]
multisine_amplitudes: [0.01, 0.005, 0.002] # [m]
multisine_phases: [0.0, 0.0, 0.0]          # [rad]
# excitation (identification runs, eh-bag identify): multisine of harmonics with amplitudes 1/sqrt(f),
# Schroeder phases,
# scaled to the tightest of the three bounds below
excitation_amplitude: 0.035         # [m] bound on |r - offset|
excitation_max_velocity: 0.3        # [m/s] bound on |r'| (valve flow)
excitation_max_acceleration: 10.0   # [m/s^2] bound on |r''| (force)
excitation_min_frequency: 0.2       # [Hz] lowest line; the signal repeats every 1/f s
excitation_max_frequency: 10.0      # [Hz] highest line
excitation_components: 16           # [-] number of lines (distinct harmonics)
