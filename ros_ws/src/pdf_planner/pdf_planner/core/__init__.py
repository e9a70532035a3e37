"""The numerical core: every formula of the paper lives here, in numpy and scipy, with numba for
the kernels every step calls; never rclpy (a test enforces it)."""
