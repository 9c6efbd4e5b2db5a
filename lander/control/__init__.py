"""Control: the outer loop of the cascade (the autopilot runs the inner one)."""
