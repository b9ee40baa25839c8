"""pandas and scipy only: metrics and t-tests, the paper's transcribed tables and
claims, the report."""
