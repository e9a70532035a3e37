"""The ocean current: ground truth (synthetic, HF radar), the eq.-20 network and the
planner's windows of it."""
