"""The static world in numpy: layouts and their files, the arena generators and the
environment registry, urban lanes, clearance and homing grids, bin indexes. Never sees
a `SimConfig`."""
