"""Plain numerical core (numpy/scipy only, never rclpy): every formula of the paper lives here."""
