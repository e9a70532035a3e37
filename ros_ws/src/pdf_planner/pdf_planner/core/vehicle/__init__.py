"""The AUVs: dynamics and energy (eqs. 1-3), obstacle sensing, deployment."""
