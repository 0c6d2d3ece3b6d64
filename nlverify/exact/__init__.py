"""Exact rational decisions: zero tests, rank, LDLᵀ and positive definiteness, eigenvalue bounds,
the rounding policy, Gram identities. Every True/False here is proven; None means undecided."""

from nlverify.exact.decide import decide_positive, decide_zero, exact_rank, hurwitz_coefficients, is_tame
from nlverify.exact.eigen import containment_factor, eigenvalue_bound, norm_bound, rayleigh_quotient
from nlverify.exact.ldl import Decision, is_psd, ldl_factors, positive_definite, positive_semidefinite
from nlverify.exact.rational import q, round_rational
from nlverify.exact.rounding import DENOMINATORS, above, below, nearest

__all__ = ["decide_zero", "decide_positive", "exact_rank", "hurwitz_coefficients", "is_tame", "eigenvalue_bound",
           "rayleigh_quotient", "norm_bound", "containment_factor", "Decision", "positive_definite",
           "positive_semidefinite", "is_psd", "ldl_factors", "q", "round_rational", "DENOMINATORS", "above",
           "below", "nearest"]
