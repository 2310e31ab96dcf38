# Lockstep preset of the EH loop (ROS 2 params file; `eh-bringup run --mode lockstep` and `make demo`
# load it). SI units. The simulator owns time: it advances one period when the command for it
# arrived; deterministic, as fast as the machine allows. Needs plant_sim_node (no hardware).
# Sections are `/**/<node name>`: they apply to the node in whatever namespace it runs (eh-bringup
# and the launch file push /eh; the topics are relative to it).
/**/plant_sim_node:
  ros__parameters:
    mode: lockstep
    config_file: ""                  # empty: eh_plant_sim/config/plant.yaml
    duration_s: 0.0                  # [s] stop at this sim time (0: until SIGINT; the bringup sets it)
    resend_period_s: 0.05            # [s] re-send the sample while peers are still discovering
    # Matched subscriptions each sensor topic and /clock needs before the first step. In the container's
    # cycle (the default layout) the loop's nodes take the samples directly: none. The bringup adds
    # the loop's own for --layout processes (joint_states: reference + controller; load_pressure,
    # spool: controller; /clock: reference) and one for the recorder when it records.
    min_subscribers:
      joint_states: 0
      load_pressure: 0
      spool: 0
      clock: 0
    settle_s: 0.4                    # [s] after matching, for discovery to complete on both sides
    startup_timeout_s: 30.0          # [s] give up (exit 1) when the subscribers did not match by then
    flush_timeout_s: 5.0             # [s] at exit, wait (at most) for the last samples to be acknowledged
    diagnostics_period_s: 0.1        # [s]
    publish_spool_velocity: true
    load_enabled: true               # external load M(t) = 1500 + 240 sin(12 t) N (Sec. IV)
    friction_enabled: true           # Fr(x2) of eq. (46)
    load_scale: 1.0
    friction_scale: 1.0
    executor: events
/**/reference_node:
  ros__parameters:
    use_sim_time: true               # follow the simulator's /clock (rclpy TimeSource)
    mode: lockstep
    config_file: ""                  # empty: eh_reference/config/reference.yaml
    kind: ""                         # empty: the file's (chen)
    min_subscribers: 0               # reference subscribers before the first sample (+1 controller in
                                     # --layout processes, +1 recorder)
    settle_s: 0.4                    # [s]
    startup_timeout_s: 30.0          # [s]
    flush_timeout_s: 5.0             # [s]
    diagnostics_period_s: 0.1
    executor: events
/**/controller_node:
  ros__parameters:
    use_sim_time: true               # follow the simulator's /clock (rclpy TimeSource)
    mode: lockstep
    controller_kind: bcsm-hinf
    controller_preset: ""            # empty: the kind's default preset
    controller_overrides: ""         # YAML mapping of dotted paths, e.g. "{u_max: 0.008}"
    control_rate_hz: 1000.0          # [Hz]
    stale_timeout_s: 0.01            # [s] watchdog: 10 control periods (3-5 on a dedicated machine)
    reset_after_s: 0.2               # [s] longer faults reset the law; shorter ones resume with it held
    recovery_ticks: 20               # good ticks before re-engaging after a long fault
    max_stamp_lead_s: 60.0           # [s] absurd stamps only (staleness: arrival time)
    max_stamp_age_s: 60.0            # [s] absurd stamps only (staleness: arrival time)
    diagnostics_period_s: 0.1        # [s]
    executor: events
    gc_mode: freeze
    fifo_priority: 0                 # SCHED_FIFO priority when permitted (0: off)
/**/recorder_node:
  ros__parameters:
    use_sim_time: true               # follow the simulator's /clock (rclpy TimeSource)
    record_clock: true
