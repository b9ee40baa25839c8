"""matplotlib only, from run folders: the paper's figures, the figures beyond the paper,
the arena drawing, and `build_all` (also `python -m opiga_ti.figures RUN_DIR`)."""
