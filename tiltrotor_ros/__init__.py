"""Cat-inspired gaits for a tilt-rotor (Shen & Tsuchiya, Robotics 2022, 11, 60).

``tiltrotor_ros.core`` is the ROS-free numerical core (model, integrators, controller,
decouplers, references, metrics); ``tiltrotor_ros.gaits`` holds the gait tables and their
singularity analysis; ``tiltrotor_ros.engine`` flies a run in-process. Importing this package
never imports ROS.
"""

__version__ = "0.1.0"
