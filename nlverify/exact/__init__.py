"""Exact rational decisions: zero tests, rank, LDLᵀ and positive definiteness, rounding, Gram identities."""
