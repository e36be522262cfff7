"""The plant node: the simulator that owns simulated time and drives the lockstep."""
