# Example parameters for every node of the graph (the defaults). Use with
#   ros2 run tiltrotor_ros <node> --ros-args -r __ns:=/tiltrotor --params-file config/example_params.yaml
# Generated (a test keeps it current): python -m tiltrotor_ros.nodes.parameters > config/example_params.yaml
/tiltrotor/sim_node:
  ros__parameters:
    use_sim_time: false
    duration_s: 40.0
    integrator: "bs3"
    peers: "gait_scheduler,reference_generator,controller"
    watchdog_timeout_s: 10.0
    startup_timeout_s: 60.0
    step_ns: 1000000
    initial_rotor_speed: 300.0
    mass_kg: 0.429
    arm_m: 0.1785
    gravity: 9.8
    kf: 8.048e-06
    km: 2.423e-07
    inertia: [0.00224, 0.00299, 0.0048]
    gyroscopic: false
/tiltrotor/gait_scheduler:
  ros__parameters:
    use_sim_time: false
    lookahead_steps: 0
    step_ns: 1000000
    steps: 40000
    batch_period_s: 0.0
    niceness: 0
    gait: "trot"
    gait_file: ""
    period_s: 1.0
    scale: 0
/tiltrotor/reference_generator:
  ros__parameters:
    use_sim_time: false
    lookahead_steps: 0
    step_ns: 1000000
    steps: 40000
    batch_period_s: 0.0
    niceness: 0
    reference: "line"
/tiltrotor/controller:
  ros__parameters:
    use_sim_time: false
    decoupler: "modified"
    gains_reading: "cascade"
    gains_k1: [1.0, 1.0, 1.0, 10.0]
    gains_k2: [10.0, 10.0, 1.0, 5.0]
    gains_k3: [50.0, 50.0, 1.0, 10.0]
    kp: 0.25
    kd: 1.5
    attitude_ff: "rate"
    tilt_rate_ff: true
    max_tilt_ref_rad: 0.5
    singular_threshold: 0.001
    damping: 0.05
    omega_min: 10.0
    omega_max: 2000.0
    step_ns: 1000000
    initial_rotor_speed: 300.0
    mass_kg: 0.429
    arm_m: 0.1785
    gravity: 9.8
    kf: 8.048e-06
    km: 2.423e-07
    inertia: [0.00224, 0.00299, 0.0048]
    gyroscopic: false
/tiltrotor/recorder:
  ros__parameters:
    use_sim_time: false
    bag: "bags/flight"
    expected_steps: 40000
    run_config: ""
    chunk_size: 1048576
    batch_period_s: 0.005
    niceness: 0
