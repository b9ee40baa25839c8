"""`SimConfig`, the composition of every component's settings, and the regimes
(ideal, paper) with their profiles."""
