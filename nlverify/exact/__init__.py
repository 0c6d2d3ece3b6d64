"""Exact rational decisions. Every True/False here is proven; None means undecided.

- ``decide``: zero and sign of constants, exact rank, Hurwitz coefficients
- ``ldl``: positive (semi)definiteness of exact matrices (``positive_definite``, ``Decision``)
- ``eigen``: proven rational eigenvalue bounds, norms, ellipsoid containment
- ``rounding``: the one policy by which a float becomes the rational a proof checks
- ``rational``, ``gram``: fmpq conversions; Gram identities zᵀQz = p and their exact projection

No re-exports here: importing a submodule stays cheap (``decide`` needs no numpy).
"""
