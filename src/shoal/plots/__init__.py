"""Figures from a Result. matplotlib is imported lazily, inside the functions."""
