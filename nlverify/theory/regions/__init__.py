"""Regions of attraction and ultimate bounds: quadratic V of a linearization proven on a sublevel set by exact and interval arithmetic."""
