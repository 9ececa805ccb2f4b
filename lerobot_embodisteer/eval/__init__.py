"""Rollouts of a policy in the simulator, metrics (TSR / RWD / COR) and result tables."""
