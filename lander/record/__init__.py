"""The flight recorder: every tick to MCAP, and reading it back for replay and plots."""
