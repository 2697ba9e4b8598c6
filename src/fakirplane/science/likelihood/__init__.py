"""The likelihood of a series: its terms, solver and contamination."""
