# Example parameters for every node of the graph (the defaults). Use with
#   ros2 run tiltrotor_ros <node> --ros-args -r __ns:=/tiltrotor --params-file config/example_params.yaml
# Regenerate: python -c 'from tiltrotor_ros.nodes.parameters import example_yaml; print(example_yaml())'
/tiltrotor/sim_node:
  ros__parameters:
    use_sim_time: true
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
    use_sim_time: true
    gait: "trot"
    gait_file: ""
    period_s: 1.0
    scale: 0
/tiltrotor/reference_generator:
  ros__parameters:
    use_sim_time: true
    reference: "line"
/tiltrotor/controller:
  ros__parameters:
    use_sim_time: true
    decoupler: "modified"
    gains_reading: "cascade"
    gains_k1: [1.0, 1.0, 1.0, 10.0]
    gains_k2: [10.0, 10.0, 1.0, 5.0]
    gains_k3: [50.0, 50.0, 1.0, 10.0]
    kp: 1.0
    kd: 2.0
    attitude_ff: "rate"
    tilt_rate_ff: false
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
    use_sim_time: true
    bag: "bags/flight"
    expected_steps: 40000
    run_config: ""
    chunk_size: 1048576
