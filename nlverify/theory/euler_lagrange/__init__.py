"""Euler-Lagrange plants: structure (Christoffel symbols, skew symmetry) and sound bounds d_m, d_M, k_c, k_g, k_v (Eqs. (46)-(52))."""
