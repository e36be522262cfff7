"""The ``tiltrotor`` command line."""
