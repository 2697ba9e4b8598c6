"""Avalanches found in balance traces."""
