"""The potential of eq. 21 and each AUV's planner (eqs. 13-22), local minima, goals."""
