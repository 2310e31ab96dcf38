# Real-time preset of the EH loop (ROS 2 params file; eh_bringup/launch/eh_loop.launch.xml and
# `eh-bringup run --mode realtime` load it). SI units. Steady-clock timers, independent nodes, as
# with hardware: with a hardware driver instead of plant_sim_node, its section is simply unused.
# Sections are `/**/<node name>`: they apply to the node in whatever namespace it runs (eh-bringup
# and the launch file push /eh; the topics are relative to it).
/**/plant_sim_node:
  ros__parameters:
    mode: realtime
    config_file: ""                  # empty: eh_plant_sim/config/plant.yaml
    fifo_priority: 50                # SCHED_FIFO of its executor thread if permitted: the stand-in for a
                                     # hardware driver in its own process runs as a driver's cycle would
    cpu_latency_us: 0                # [us] CPU wake-up latency held while it runs in its own process
                                     # (/dev/cpu_dma_latency; 0: idle CPUs poll; -1: the system's)
    command_timeout_s: 0.1           # [s] valve centred (u = 0) after this long without command
    diagnostics_period_s: 0.1        # [s]
    publish_spool_velocity: true
    cpus: ""                         # CPU affinity of all threads, e.g. "0" (empty: leave alone)
    load_enabled: true               # external load M(t) = 1500 + 240 sin(12 t) N (Sec. IV)
    friction_enabled: true           # Fr(x2) of eq. (46)
    load_scale: 1.0
    friction_scale: 1.0
    executor: events
/**/reference_node:
  ros__parameters:
    mode: realtime
    config_file: ""                  # empty: eh_reference/config/reference.yaml
    kind: ""                         # empty: the file's (chen)
    rate_hz: 1000.0                  # [Hz]
    reengage_after_s: 0.2            # [s] re-engage from the current position after a data gap
    diagnostics_period_s: 0.1
    executor: events
    cpus: ""                         # e.g. "0": off the controller's CPU
    fifo_priority: 40                # SCHED_FIFO of its executor thread if permitted, below the loop's (its
                                     # own process only): at normal priority a busy host starved it past
                                     # the controller's watchdog
/**/controller_node:
  ros__parameters:
    mode: realtime
    controller_kind: bcsm-hinf
    # The law that tolerates where its command lands: in the container's cycle the command reaches the
    # plant 0.2-0.3 ms into the period it answers (sub-step 3 of 10 in 91 % of the periods, measured), and
    # 'tuned' chatters from 0.3 ms on (offline, `python -m eh_bringup.bench delay`: command variation 12x at
    # 3 sub-steps, and 2.1 mm max error with 5 ms stalls against 0.46 mm), while 'driver' (designed for a
    # full period) is the same from 0 to 10 sub-steps (0.055-0.061 mm RMS). docs/performance.md, "The
    # composed law". With the plant in another process eh-bringup and the launch file load
    # config/driver.yaml over this (the same law).
    controller_preset: driver
    controller_overrides: ""         # YAML mapping of dotted paths, e.g. "{u_max: 0.008}"
    control_rate_hz: 1000.0          # [Hz]
    stale_timeout_s: 0.01            # [s] watchdog: 10 control periods (3-5 on a dedicated machine)
    stale_recheck: true              # confirm a sample turned stale at the next check (+<= 1 period)
    own_stall_after_s: 0.002         # [s] the controller's own stalls beyond 2 periods do not age the sensors:
                                     # a stall of the machine that froze it and the driver is no sensor fault
    reset_after_s: 0.2               # [s] longer faults reset the law; shorter ones resume with it held
    recovery_ticks: 20               # good ticks before re-engaging after a long fault
    align_reference: true            # evaluate the reference at the measurement's stamp (Taylor shift)
    max_stamp_lead_s: 60.0           # [s] absurd stamps only (staleness: arrival time)
    max_stamp_age_s: 60.0            # [s] absurd stamps only (staleness: arrival time)
    diagnostics_period_s: 0.1        # [s]
    timing: sensor                   # a step on each new sensor sample, the 1 kHz timer as fallback (make bench)
    busy_tail_s: 0.0002              # [s] timing loop: busy wait before each deadline
    poll_period_s: 0.0001            # [s] timing loop: sleep + non-blocking polls between deadlines (0: block)
    executor: events
    gc_mode: freeze
    fifo_priority: 50                # SCHED_FIFO priority of the executor thread if permitted (0: off); a
                                     # refusal only warns. It waits for messages, so it cannot starve the host
    cpu_latency_us: 0                # [us] CPU wake-up latency held while the loop runs (/dev/cpu_dma_latency,
                                     # as cyclictest; 0: idle CPUs poll instead of halting, the late periods
                                     # of an idle VM's wake-ups gone; -1: the system's); a refusal only warns
    cpus: ""                         # e.g. "1": a CPU of its own (the others elsewhere), docs/deployment.md
/**/recorder_node:
  ros__parameters:
    record_clock: false
