"""The commands: shared command-line plumbing, the sweep, calibrate, bench and render."""
