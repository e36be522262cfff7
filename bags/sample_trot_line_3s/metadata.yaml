rosbag2_bagfile_information:
  version: 9
  storage_identifier: "mcap"
  duration:
    nanoseconds: 2999000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 21000
  topics_with_message_count:
    - topic_metadata:
        name: "/clock"
        type: "rosgraph_msgs/msg/Clock"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/odom"
        type: "nav_msgs/msg/Odometry"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/rotor_state"
        type: "sensor_msgs/msg/JointState"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/tilt_setpoint"
        type: "sensor_msgs/msg/JointState"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/reference"
        type: "trajectory_msgs/msg/JointTrajectory"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/rotor_cmd"
        type: "sensor_msgs/msg/JointState"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
      message_count: 3000
    - topic_metadata:
        name: "/tiltrotor/controller_status"
        type: "sensor_msgs/msg/JointState"
        serialization_format: "cdr"
        offered_qos_profiles: "- history: keep_all\n  depth: 0\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
        type_description_hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
      message_count: 3000
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - "sample_trot_line_3s_0.mcap"
  files:
    - path: "sample_trot_line_3s_0.mcap"
      starting_time:
        nanoseconds_since_epoch: 0
      duration:
        nanoseconds: 2999000000
      message_count: 21000
  custom_data:
    run_config: "{\"gait\": \"trot\", \"period_s\": 1.0, \"scale\": null, \"reference\": \"line\", \"duration_s\": 3.0, \"gait_file\": null, \"controller\": {\"decoupler\": \"modified\", \"gains\": {\"k1\": [1.0, 1.0, 1.0, 10.0], \"k2\": [10.0, 10.0, 1.0, 5.0], \"k3\": [50.0, 50.0, 1.0, 10.0]}, \"reading\": \"cascade\", \"position\": {\"kp\": 0.25, \"kd\": 1.5}, \"attitude_ff\": \"rate\", \"tilt_rate_ff\": true, \"max_tilt_ref_rad\": 0.5, \"singular_threshold\": 0.001, \"damping\": 0.05, \"omega_min\": 10.0, \"omega_max\": 2000.0, \"dt\": 0.001}, \"vehicle\": {\"mass_kg\": 0.429, \"arm_m\": 0.1785, \"gravity\": 9.8, \"kf\": 8.048e-06, \"km\": 2.423e-07, \"inertia\": [0.00224, 0.00299, 0.0048], \"gyroscopic\": false}, \"integrator\": \"bs3\", \"dt_ns\": 1000000, \"initial_rotor_speed\": 300.0, \"sup_start_s\": 20.0, \"gait_table_toml\": \"# Gait table 'trot'. Generated by `python -m tiltrotor_ros.gaits.construct`;\\n# edit the generator's FOOTFALLS, or copy this file and pass it with --gait-file.\\n# Touchdowns (fraction of the stride): LF 0, RH 0, RF 0.5, LH 0.5; duty factor 0.5;\\n# sweep +-30 deg about 0 deg before scaling; rotor signs (+, +, -, -).\\nname = \\\"trot\\\"\\nlabel = \\\"T\\\"\\ndescription = \\\"Trot (the earlier cat-trot paper): diagonal pairs LF+RH and RF+LH half a period apart, symmetric sweep. Invertible near zero attitude for any amplitude.\\\"\\nsource = \\\"[assumption] Reconstructed: the paper's figure for this gait is lost. Footfall timing from textbook cat gait data (Vilensky 1991 was not reachable), each leg a piecewise-linear sweep (offset + A at touchdown, offset - A at liftoff), rotors 1..4 = legs LF, LH, RH, RF with the signs above; see tiltrotor_ros/gaits/construct.py and README 'Gaits'.\\\"\\ninterpolation = \\\"linear\\\"\\ndefault_scale = 1\\n\\n[keyframes]\\nphase = [0, 0.5]\\n#            alpha_1   alpha_2   alpha_3   alpha_4   (deg)\\nalpha_deg = [\\n    [  30.0000,  -30.0000,  -30.0000,   30.0000],  # phase 0\\n    [ -30.0000,   30.0000,   30.0000,  -30.0000],  # phase 0.5\\n]\\n\", \"tiltrotor_ros_version\": \"0.1.0\", \"python\": \"3.11.7\", \"engine\": \"ros\"}"
  ros_distro: "jazzy"
