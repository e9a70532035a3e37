"""PDF-guided path planning for fleets of AUVs (Ferrari, Foderaro and Tremblay)."""
