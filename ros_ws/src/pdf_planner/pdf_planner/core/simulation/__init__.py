"""The simulated mission: the world the simulator steps, the lockstep, the checks
before a run."""
