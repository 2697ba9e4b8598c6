"""The likelihood of a series: its terms, its solver and what is read from its fit."""
