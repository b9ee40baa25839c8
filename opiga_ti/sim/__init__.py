"""From a `SimConfig` to result tables: the static scene, world features (nests, cars),
the batch and its kernel world, the run loop, the tables."""
