"""File input/output: results CSV, summaries (and later SSP/FMU archives)."""
