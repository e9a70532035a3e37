"""Cooperative track detection: P_t (eqs. 5-8) and the NLP over the mixing weights
(eqs. 10-12), with its reachable and mission variants."""
