"""Rigorous interval (ball) arithmetic: boxes, regions and the one box cover."""
