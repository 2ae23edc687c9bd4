"""Post-processing and plots (matplotlib, Agg backend)."""
