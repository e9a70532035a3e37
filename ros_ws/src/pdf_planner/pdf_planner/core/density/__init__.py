"""The goal PDF: the time-varying Gaussian mixture of eq. 9."""
