# Example 1 of the paper with its gains (Section 4); load with
#   ros2 run <pkg> <node> --ros-args --params-file example1.yaml
# Generated from the schema in nftsmc_core.params (tests keep it in sync).
observer:
  ros__parameters:
    k: 2.0
    beta: 1.0
    epsilon: 1.0
    p0: 3
    q0: 5
    tau_d: 0.01
    phi_o: 0.0
    model: example1
    rate_hz: 1000.0
    max_interval: 3.0
    restart_after: 1.0
    input_limit: 1000000.0
    command_source: stamped
    mode: realtime
    reliability: best_effort
    qos_depth: 10
    drop_rate: 0.0
    drop_seed: 0
    niceness: -10
    thread_priority: 50
    autostart: true
controller:
  ros__parameters:
    law: nftsmc
    use_observer: true
    c1: 4.0
    c0: 4.0
    lambda: 10.0
    mu: 2.0
    eta: 0.6
    kappa: 1.0
    gamma: 3.0
    w_min: 0.001
    phi: 0.0
    u_max: 100.0
    derivative_mode: analytic
    pp_poles:
    - -2.0
    - -2.0
    - -2.0
    smc_gain: 1.5
    reference: none
    reference_amplitude: 0.5
    reference_frequency: 0.2
    reference_offset: 0.0
    reference_time_constant: 0.5
    model: example1
    rate_hz: 1000.0
    max_interval: 3.0
    restart_after: 1.0
    input_limit: 1000000.0
    estimate_timeout: 10.0
    estimate_hold: 50.0
    max_state_age: 50.0
    mode: realtime
    reliability: best_effort
    qos_depth: 10
    drop_rate: 0.0
    drop_seed: 0
    niceness: -10
    thread_priority: 50
    autostart: true
plant:
  ros__parameters:
    model: example1
    x0:
    - -1.0
    - 1.5
    - 1.0
    rate_hz: 1000.0
    command_source: stamped
    command_max_age: 50.0
    command_timeout: 50.0
    safe_command: zero
    timing_stats: false
    substeps: 10
    mode: realtime
    wait_for_subscribers: 2
    u_limit: 100.0
    reliability: best_effort
    qos_depth: 10
    drop_rate: 0.0
    drop_seed: 0
    niceness: -10
    thread_priority: 50
    autostart: true
    duration: 0.0
