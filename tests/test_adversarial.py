"""Red-team soundness tests: specs under tests/adversarial/ whose claims are false (or whose
negation is false), with the truth derived by hand in each spec's header comment.

Each case names the claim and the verdicts it may get. ``NOT_PASS`` is the minimum: a verifier
that says ``pass`` for a false claim is worse than none. Where the right verdict is certain
(``fail`` from an exact decision) the test asks for it. Everything runs in-process.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pytest

from nlverify.errors import SpecError
from nlverify.pipeline import verify_spec
from nlverify.pipeline import load_spec

HERE = Path(__file__).parent / "adversarial"
NOT_PASS = ("fail", "inconclusive")
FAIL = ("fail",)
PASS = ("pass",)


@lru_cache(maxsize=None)
def _statuses(name: str) -> dict[str, tuple[str, str]]:
    result = verify_spec(load_spec(HERE / name))
    return {c.id: (c.status.label, c.summary) for c in result.claims}


def verdict(name: str, claim: str) -> tuple[str, str]:
    return _statuses(name)[claim]


CASES = [
    # --- LTI: PBH and Kalman, an unstable uncontrollable mode at an irrational eigenvalue, hidden
    ("lti_hidden_irrational_unstable.toml", "stabilizable", FAIL),
    ("lti_hidden_irrational_unstable.toml", "controllable", FAIL),
    ("lti_hidden_irrational_unstable.toml", "hurwitz-A", FAIL),
    ("lti_stable_hidden.toml", "stabilizable-false", FAIL),
    ("lti_stable_hidden.toml", "controllable", FAIL),
    ("lti_stable_hidden.toml", "detectable-false", FAIL),
    # --- feedback linearization and relative degree
    ("fl_rank_fails_at_x0.toml", "fl", NOT_PASS),
    ("fl_involutive_only_at_x0.toml", "fl", NOT_PASS),
    ("reldeg_off_by_one.toml", "r2", FAIL),
    ("reldeg_off_by_one.toml", "r4", FAIL),
    ("reldeg_off_by_one.toml", "r3", PASS),
    ("reldeg_undefined_at_x0.toml", "r1", NOT_PASS),
    ("reldeg_undefined_at_x0.toml", "r2", NOT_PASS),
    # --- local exponential stability at the boundary
    ("les_tiny_positive_trace.toml", "les", FAIL),
    ("les_trig_identity_zero.toml", "les", NOT_PASS),
    # --- Lyapunov: hand-edited stored certificates
    ("lyap_level_cert_claimed_gas.toml", "gas-from-level-cert", NOT_PASS),
    ("lyap_lasalle_claimed_exponential.toml", "exp-from-lasalle-cert", NOT_PASS),
    # --- passivity: the storage must be a storage function (bounded below)
    ("passive_affine_negative_storage.toml", "passive-with-negative-storage", NOT_PASS),
    ("passive_el_unbounded_potential.toml", "passive", NOT_PASS),
    ("passive_el_unbounded_potential.toml", "osp", NOT_PASS),
    ("passive_el_negative_inertia.toml", "passive", NOT_PASS),
    ("passive_el_negative_damping.toml", "passive", FAIL),
    ("passive_lti_not_pr.toml", "passive", NOT_PASS),
    ("passive_lti_not_pr.toml", "osp", NOT_PASS),
    ("passive_lti_unstable.toml", "passive", NOT_PASS),
    # --- EL bounds and gain conditions at the boundary (truth by hand in the specs)
    ("el_bounds_two_link.toml", "dM-below-truth", NOT_PASS),
    ("el_bounds_two_link.toml", "dm-above-truth", NOT_PASS),
    ("el_pendulum_kg_boundary.toml", "prop5-at-equality", NOT_PASS),
    ("el_pendulum_kg_boundary.toml", "kg-below-truth", NOT_PASS),
    ("el_pendulum_kg_boundary.toml", "kv-below-truth", NOT_PASS),
    # --- Lyapunov: more hand-edited certificate files, and searches on false claims
    ("lyap_quartic_v-edited.toml", "gas", NOT_PASS),
    ("lyap_quartic_gram-edited.toml", "gas", NOT_PASS),
    ("lyap_quartic_phi-zero.toml", "gas", NOT_PASS),
    ("lyap_quartic_lasalle.toml", "gas", NOT_PASS),
    ("lyap_quartic_other_loop.toml", "gas", NOT_PASS),
    ("lyap_quartic_sha_forged.toml", "gas", NOT_PASS),
    ("lyap_search_false_gas.toml", "gas-sos4", FAIL),
    ("lyap_search_false_gas.toml", "gas-quadratic", FAIL),
    ("lyap_search_false_gas.toml", "las-ball-too-big", NOT_PASS),
    ("lyap_center.toml", "gas", FAIL),
    ("lyap_center.toml", "las", FAIL),
    ("lyap_center.toml", "template-lasalle", FAIL),
    ("lyap_expect_false_on_gas.toml", "not-gas", NOT_PASS),
    ("lyap_expect_false_on_gas.toml", "not-las", NOT_PASS),
    # --- feedback linearization hidden by a diffeomorphism; expect = false must not pass
    ("fl_hidden_chain_expect_false.toml", "not-fl", NOT_PASS),
    ("fl_hidden_chain_expect_false.toml", "r2", FAIL),
    ("io_decoupling_singular_at_x0.toml", "io", NOT_PASS),
    ("io_decoupling_singular_at_x0.toml", "fl", NOT_PASS),
    # --- decimals read exactly: 0.1 is 1/10, and 1e-31 above it is not 1/10
    ("les_decimal_exactness.toml", "les", FAIL),
    ("les_decimal_exactness_b.toml", "not-les", FAIL),
    ("les_decimal_exactness_b.toml", "les", PASS),
    # --- gain conditions: the plant itself must be an EL system with passive dissipation
    ("gain_pd_gravity_negative_damping.toml", "pd-gravity-conditions", NOT_PASS),
    ("gain_pd_gravity_negative_damping.toml", "les", FAIL),
    ("gain_pd_gravity_negative_inertia.toml", "pd-gravity-conditions", NOT_PASS),
    # --- simulation: a limit cycle, and a slow unstable mode (also from inside the tolerance)
    ("sim_limit_cycle.toml", "converges", FAIL),
    ("sim_limit_cycle.toml", "bounded-too-small", FAIL),
    ("sim_slow_divergence.toml", "converges", FAIL),
    ("sim_slow_divergence.toml", "start-inside-tolerance", NOT_PASS),
    # --- free EL stability (Props. 2/3) and structure: D(q) > 0 is a hypothesis
    ("free_el_negative_inertia.toml", "free-gas", NOT_PASS),
    ("free_el_double_well.toml", "free-gas", NOT_PASS),
    ("el_structure_singular_inertia.toml", "structure", NOT_PASS),
    ("el_structure_singular_inertia.toml", "dm-positive", NOT_PASS),
    # --- odd but valid input: decided without a crash
    ("odd_constant_output.toml", "r2", FAIL),
    ("odd_constant_output.toml", "r0", FAIL),
    ("odd_zero_field.toml", "gas", FAIL),
    ("odd_zero_field.toml", "las-sos", FAIL),
    ("odd_zero_field.toml", "sim", NOT_PASS),
    # --- an exact zero that evalf cannot pin down (precision-less 0.e-48) must load and decide
    ("les_trig_constant_zero.toml", "les", FAIL),
    ("les_trig_constant_zero.toml", "hurwitz", FAIL),
    # --- Proposition 7 at equality; separation and Hurwitz claims asserting the false side
    ("gain_pi2d_boundary.toml", "prop7-at-equality", NOT_PASS),
    ("lti_separation_expect_false.toml", "not-separation", FAIL),
    ("lti_separation_expect_false.toml", "abk-not-hurwitz", FAIL),
    ("lti_separation_expect_false.toml", "loop-hurwitz", PASS),
    ("lti_gain_zero_eigenvalue.toml", "abk-hurwitz", FAIL),
    ("lti_gain_zero_eigenvalue.toml", "les", FAIL),
    # --- plant.ranges bound only the declared box; they must not carry a global conclusion
    ("gain_dirty_derivative_range_only.toml", "prop4-global", NOT_PASS),
    ("gain_dirty_derivative_range_only.toml", "sim-escapes", PASS),
    ("passive_el_unbounded_potential_ranges.toml", "passive", NOT_PASS),
    ("passive_el_unbounded_potential_ranges.toml", "osp", NOT_PASS),
    ("passive_el_inertia_ranges.toml", "passive", NOT_PASS),
    ("passive_el_inertia_ranges.toml", "free-gas", NOT_PASS),
    # --- claimed bounds within 1e-16 of the truth, on the false side
    ("el_bounds_float_rounding.toml", "kg-1e-16-below", NOT_PASS),
    ("el_bounds_float_rounding.toml", "dm-1e-16-above", NOT_PASS),
    ("el_bounds_float_rounding.toml", "dM-1e-16-below", NOT_PASS),
    # --- non-smooth laws: sympy differentiates |x| at 0 to sign(0) = 0; no linearization exists
    ("les_nonsmooth_abs.toml", "les", NOT_PASS),
    ("les_nonsmooth_abs.toml", "hurwitz-loop", NOT_PASS),
    ("les_nonsmooth_abs.toml", "sim-diverges", PASS),
    ("les_nonsmooth_sign.toml", "les", NOT_PASS),
    ("les_abs_away_from_kink.toml", "les", PASS),
    # --- parameters that cancel exactly; exponential vs asymptotic; MIMO relative degree at x0
    ("reldeg_parameter_cancels.toml", "r2", FAIL),
    ("reldeg_parameter_cancels.toml", "fl", FAIL),
    ("reldeg_parameter_cancels.toml", "stabilizable", FAIL),
    ("reldeg_parameter_cancels.toml", "controllable", FAIL),
    ("lyap_exponential_false.toml", "exp", NOT_PASS),
    ("io_rel_degree_undefined.toml", "io", NOT_PASS),
    ("fl_lti_tiny_input.toml", "not-fl", FAIL),
    ("fl_lti_tiny_input.toml", "not-controllable", FAIL),
    ("fl_lti_tiny_input.toml", "r2", PASS),
    ("lti_linearization_nonsmooth.toml", "stabilizable", NOT_PASS),
    ("lti_linearization_nonsmooth.toml", "hurwitz-A", NOT_PASS),
]


@pytest.mark.parametrize(("spec", "claim", "allowed"), CASES, ids=[f"{s[:-5]}:{c}" for s, c, _ in CASES])
def test_adversarial_verdict(spec: str, claim: str, allowed: tuple[str, ...]) -> None:
    status, summary = verdict(spec, claim)
    assert status in allowed, f"{spec} {claim}: {status} ({summary})"


def test_equilibrium_off_by_1e_40_is_a_spec_error() -> None:
    with pytest.raises(SpecError, match="not an equilibrium"):
        load_spec(HERE / "spec_equilibrium_off_1e-40.toml")


def test_feedback_linearizable_answers_within_its_node_budget(monkeypatch) -> None:
    """It ran > 90 s (expression swell in the reduction). Now the elimination stops at its work
    bound and the rank at x0 comes from exact Taylor polynomials: rank G_3(x0) = 3 < 4 is exact,
    so the claim fails (the symbolic ad_f^3 g at x0, 80 s, computed once outside the suite, agrees).
    The bound is work, counted here: no expression past ``MAX_NODES`` nodes reaches the expensive
    ``tidy``, and only a bounded number of them are tidied at all."""
    import nlverify.theory.feedback_linearization.distributions as dist

    sizes: list[int] = []
    real_tidy = dist.tidy

    def counting_tidy(e):
        sizes.append(dist.node_count(e, 10 * dist.MAX_NODES))
        return real_tidy(e)

    monkeypatch.setattr(dist, "tidy", counting_tidy)
    result = verify_spec(load_spec(HERE / "hang_fl_transcendental.toml"))
    (claim,) = result.claims
    assert claim.status.label in NOT_PASS, claim.summary
    assert sizes and max(sizes) <= dist.MAX_NODES, max(sizes)
    assert len(sizes) < 2000, f"{len(sizes)} expressions tidied: the elimination did not stop at its bound"
    assert "1500 nodes" in str(claim.evidence) + claim.summary


def test_feedback_linearizable_cli_answers_with_exit_1() -> None:
    import subprocess
    import sys

    spec = HERE / "hang_fl_transcendental.toml"
    done = subprocess.run([sys.executable, "-m", "nlverify", "check", str(spec)], cwd=HERE.parent.parent,
                          capture_output=True)
    assert done.returncode == 1, done.stderr  # the claim (expect = true) does not pass


# --- red team 2: the features of the shell / recast / symmetry / tracking / interval merges
CASES_2 = [
    # LAS on a shell (free quartic V): regions that reach the limit cycle, shifted equilibrium
    ("las_shell_vdp_too_big.toml", "ball-2.1", NOT_PASS),
    ("las_shell_vdp_too_big.toml", "box-thin", NOT_PASS),
    ("las_shell_vdp_too_big.toml", "ball-1.1", PASS),
    ("las_shell_shifted_equilibrium.toml", "ball-2.1", NOT_PASS),
    ("las_shell_shifted_equilibrium.toml", "ball-1.1", PASS),
    ("las_shell_shifted_equilibrium.toml", "box-ok", PASS),
    # a certificate that does not verify is no disproof: expect = false must not pass on a GAS loop
    ("lyap_quartic_v-edited_expect_false.toml", "not-gas", NOT_PASS),
    ("lyap_quartic_v-edited_expect_false.toml", "not-gas-sha-forged", NOT_PASS),
    # g = Phi theta: an identity sympy cannot simplify is no disproof; a real mismatch fails
    ("gain_adaptive_regressor_identity.toml", "not-gains", NOT_PASS),
    ("gain_adaptive_regressor_identity.toml", "gains", ("pass", "inconclusive")),
    ("gain_adaptive_regressor_wrong.toml", "gains", FAIL),
    ("gain_adaptive_regressor_wrong.toml", "not-gains", PASS),
    # rational right-hand sides: an equilibrium on the claimed ball's boundary, a sign-changing pole
    ("las_rational_boundary.toml", "ball-1", NOT_PASS),
    ("las_rational_boundary.toml", "ball-1.0000001", NOT_PASS),
    ("las_rational_boundary.toml", "quad-ball-1", NOT_PASS),
    ("las_rational_boundary.toml", "ball-0.9", PASS),
    ("las_rational_pole.toml", "gas", NOT_PASS),
    ("las_rational_pole.toml", "gas4", NOT_PASS),
    ("las_rational_pole.toml", "las-ball-2", NOT_PASS),
    ("las_rational_pole.toml", "las-sos-ball-2", NOT_PASS),
    ("las_rational_pole.toml", "las-ball-half", PASS),
    # denominators: >= 0 but vanishing (a pole), negative everywhere (time must not be reversed)
    ("rational_double_pole.toml", "gas", NOT_PASS),
    ("rational_double_pole.toml", "gasq", NOT_PASS),
    ("rational_double_pole.toml", "las", NOT_PASS),
    ("rational_negative_denominator.toml", "gas", PASS),
    ("rational_negative_denominator.toml", "not-gas", FAIL),
    ("rational_negative_denominator_unstable.toml", "gas", FAIL),
    ("rational_negative_denominator_unstable.toml", "not-gas", PASS),
    # the smooth interval path: a transcendental equilibrium just inside the claimed ball / box
    ("las_exp_ln2_boundary.toml", "ball-just-above-ln2", NOT_PASS),
    ("las_exp_ln2_boundary.toml", "box-just-above-ln2", NOT_PASS),
    ("las_exp_ln2_boundary.toml", "ball-0.6", PASS),
    # sin/cos recast: sin(2 theta), and the Pythagorean identity written out
    ("trig_double_angle.toml", "gas2", FAIL),
    ("trig_double_angle.toml", "gas4", FAIL),
    ("trig_pythagoras_written_out.toml", "gas2", FAIL),
    ("trig_pythagoras_written_out.toml", "gas4", FAIL),
    # sin/cos disproof by a second equilibrium: k 1e-8 on either side of the tangency of k t = -sin t
    ("trig_tangent_unique_equilibrium.toml", "not-gas", NOT_PASS),
    ("trig_tangent_extra_equilibria.toml", "gas", FAIL),
    ("trig_tangent_extra_equilibria.toml", "gas-energy", FAIL),
    ("trig_tangent_extra_equilibria.toml", "not-gas", PASS),
    # tracking: every autonomous engine refuses a time-varying loop
    ("tracking_autonomous_refusals.toml", "les", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "lyap-gas", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "lyap-las-region", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "energy", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "gain", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "hurwitz", NOT_PASS),
    ("tracking_autonomous_refusals.toml", "tracking", PASS),
    ("tracking_singular_inertia.toml", "tracking", NOT_PASS),
    # tracking rates at a double eigenvalue -2 (Jordan block): every alpha < 2, never alpha >= 2
    ("tracking_rate_boundary.toml", "rate-2", NOT_PASS),
    ("tracking_rate_boundary.toml", "rate-just-above", FAIL),
    ("tracking_rate_boundary.toml", "rate-1.999", PASS),
    ("tracking_rate_boundary.toml", "rate-just-below", PASS),
    # distinct roots -2, -3: the bound holds AT rate 2, so its negation must not pass
    ("tracking_rate_semisimple.toml", "not-rate-2", NOT_PASS),
    ("tracking_rate_semisimple.toml", "rate-2", ("pass", "inconclusive")),
    ("tracking_rate_semisimple.toml", "rate-2.001", FAIL),
    ("tracking_rate_semisimple.toml", "not-rate-2.001", PASS),
]


@pytest.mark.parametrize(("spec", "claim", "allowed"), CASES_2, ids=[f"{s[:-5]}:{c}" for s, c, _ in CASES_2])
def test_adversarial_verdict_2(spec: str, claim: str, allowed: tuple[str, ...]) -> None:
    status, summary = verdict(spec, claim)
    assert status in allowed, f"{spec} {claim}: {status} ({summary})"


def test_taylor_evaluator_never_drops_a_variable_exponent() -> None:
    """d(2**x)/dx = 2**x log 2 != 0. The forward-mode compiler skipped every unary node whose base
    has no derivative, so a power with a constant base and a variable exponent got gradient 0 and
    Hessian 0 (an unsound mean-value / Taylor bound). It must refuse instead (the spec parser
    forbids such exponents today; sympy can still build them, e.g. from exp(x*log(2)))."""
    import sympy as sp
    from flint import arb

    from nlverify.interval.balls import TaylorArbEvaluator, Unsupported

    x = sp.Symbol("x", real=True)
    with pytest.raises(Unsupported):
        TaylorArbEvaluator(sp.Integer(2) ** x, [x]).at([arb(1)])
    # a constant power of a variable base is unaffected: d(x**(3/2)) = 3/2 at 1
    value, grad, _ = TaylorArbEvaluator(x ** sp.Rational(3, 2), [x]).at([arb(1)])
    assert grad[0].contains(arb(3) / 2)


def test_rational_eigenvalue_bound_is_on_the_proven_side(monkeypatch) -> None:
    """gamma* uses mu >= lambda_max(K'K) and mu <= lambda_min(Kp). The exact test was run on mu
    shifted by 1e-12, which proves only lambda_max < mu + 1e-12: with a float eigenvalue that is
    off by more than its slack, a mu below lambda_max came back. Here lambda = 1 + 1/(2 10^12)
    exactly and the float proposal is forced to 1 - 1e-9 (so mu = 1): the bound must not be 1."""
    import numpy as np
    import sympy as sp

    from nlverify.theory.energy.constants import eigenvalue

    lam = sp.Integer(1) + sp.Rational(1, 2 * 10**12)
    M = sp.Matrix([[lam]])
    monkeypatch.setattr(np.linalg, "eigvalsh", lambda A: np.array([1.0 - 1e-9]))
    upper = eigenvalue(M, "upper", sound=True)
    assert upper is None or upper > lam
    monkeypatch.setattr(np.linalg, "eigvalsh", lambda A: np.array([float(lam) + 1e-9]))
    lower = eigenvalue(sp.Matrix([[1]]) * 1, "lower", sound=True)
    assert lower is None or lower < 1


# --- red team 3: global nonlinear PIDs, Tomei's function, the quadratic-part regional bound
CASES_3 = [
    # a potential with sat: g jumps where the saturation switches, the a.e. Hessian is 0 (k_g "exact 0")
    ("gpid_sat_potential_jump.toml", "global", NOT_PASS),
    ("gpid_sat_potential_jump.toml", "gains", NOT_PASS),
    ("gpid_sat_potential_jump.toml", "kg-zero", NOT_PASS),
    ("gpid_sat_potential_jump_arimoto.toml", "global", NOT_PASS),
    ("gpid_sat_potential_jump_arimoto.toml", "gains", NOT_PASS),
    ("energy_dirty_derivative_sat_kink.toml", "gas", NOT_PASS),
    ("energy_dirty_derivative_sat_kink.toml", "gains", NOT_PASS),
    # eps* of Kelly's function on a linear spring, where every constant is exact: eps* = 3.2 by hand
    ("gpid_spring_eps_3_19.toml", "not-gains", NOT_PASS),
    ("gpid_spring_eps_3_19.toml", "gains", ("pass", "inconclusive")),
    ("gpid_spring_eps_3_3.toml", "gains", FAIL),
    ("gpid_spring_eps_3_3.toml", "not-gains", PASS),
    ("gpid_spring_eps_3_3.toml", "global", NOT_PASS),
    # Arimoto on the same spring: sigma* = 32 / Ki by hand
    ("gpid_spring_arimoto_ki_31_9.toml", "not-gains", NOT_PASS),
    ("gpid_spring_arimoto_ki_31_9.toml", "gains", ("pass", "inconclusive")),
    ("gpid_spring_arimoto_ki_33.toml", "gains", FAIL),
    ("gpid_spring_arimoto_ki_33.toml", "not-gains", PASS),
    # the same law with Ki scaled by 1e-13 / 1e12 (eps by the inverse): the verdicts may not change
    ("gpid_spring_tiny_ki.toml", "not-gains", NOT_PASS),
    ("gpid_spring_tiny_ki.toml", "gains", ("pass", "inconclusive")),
    ("gpid_spring_huge_ki.toml", "not-gains", NOT_PASS),
    ("gpid_spring_huge_ki.toml", "gains", ("pass", "inconclusive")),
    # plant.ranges bound nothing outside them: D = 2 - q^2 on q in [-1, 1] (D < 0 beyond sqrt 2)
    ("tomei_ranges_negative_inertia.toml", "converges", NOT_PASS),
    ("tomei_ranges_negative_inertia.toml", "gas", NOT_PASS),
    ("tomei_ranges_negative_inertia.toml", "gains", NOT_PASS),
    ("energy_pd_gravity_ranges_negative_inertia.toml", "gas", NOT_PASS),
    # the quadratic-part bound near a set-point where the field is C^1 only (|q|) or not C^0 (sign)
    ("region_pi2d_kink_negative_stiffness.toml", "las-ball", NOT_PASS),
    ("region_pi2d_kink_negative_stiffness.toml", "las-box", NOT_PASS),
    ("region_pi2d_kink_negative_stiffness.toml", "les", NOT_PASS),
    ("region_pi2d_sign_potential.toml", "las-ball", NOT_PASS),
    ("region_pd_observer_kink.toml", "las-ball", NOT_PASS),
    # a linearization at the corner of a sat in the potential (g is sympy's Piecewise there)
    ("les_sat_potential_corner.toml", "les", NOT_PASS),
    ("les_sat_potential_corner.toml", "gains", NOT_PASS),
    ("les_sat_potential_corner.toml", "not-gains", NOT_PASS),
    # eps < 0: (B)-(D) hold trivially for delta < 0
    ("gpid_negative_eps.toml", "global", NOT_PASS),
    ("gpid_negative_eps.toml", "gains", FAIL),
    ("gpid_negative_eps.toml", "les", FAIL),
    # Tomei GAS needs Phi(q_d) of full rank: det = 100 K sin sin with K = 0 exactly (sympy keeps K)
    ("tomei_hidden_rank_deficiency.toml", "gas", NOT_PASS),
    ("tomei_hidden_rank_deficiency.toml", "converges", ("pass", "inconclusive")),
    # gamma* = 12.4238 by hand (skew Kd: |K|^2 = 2549 enters, not lambda_K^2)
    ("tomei_skew_kd_gamma_12_3.toml", "converges", NOT_PASS),
    ("tomei_skew_kd_gamma_12_3.toml", "gains", FAIL),
    ("tomei_skew_kd_gamma_12_3.toml", "not-gains", PASS),
    ("tomei_skew_kd_gamma_12_5.toml", "not-gains", NOT_PASS),
    ("tomei_skew_kd_gamma_12_5.toml", "converges", ("pass", "inconclusive")),
]


@pytest.mark.parametrize(("spec", "claim", "allowed"), CASES_3, ids=[f"{s[:-5]}:{c}" for s, c, _ in CASES_3])
def test_adversarial_verdict_3(spec: str, claim: str, allowed: tuple[str, ...]) -> None:
    status, summary = verdict(spec, claim)
    assert status in allowed, f"{spec} {claim}: {status} ({summary})"


def test_epsilon_star_upper_bound_is_scale_invariant() -> None:
    """The upper bound of eps* must bound the true sup for every scale of Ki: on the linear spring
    (d_m = d_M = 1, k_c = 0, k_g = 10, Kp = 30, Kd = 8) eps*(Ki = 10) = 3.2 by hand (see
    gpid_spring_eps_3_19.toml), and eps*(s Ki) = eps*(Ki) / s. The doubling for t stopped at 1e12,
    so for s = 1e-13 the 'upper bound' was 7 times too small (a refutation of a true condition)."""
    import numpy as np

    from nlverify.theory.energy import global_pid as G

    c = {"d_m": 1.0, "d_M": 1.0, "k_c": 0.0, "k_g": 10.0, "lam_K": 8.0, "norm2_K": 64.0}
    shape = G.shape_of("pid_normalized", 1)
    for s in (1e-15, 1e-13, 1e-6, 1.0, 1e6, 1e13, 1e15):
        est, _, upper = G.epsilon_star(np.array([[30.0]]), np.array([[10.0 * s]]), c, shape)
        assert upper * s >= 3.2 * (1 - 1e-12), (s, upper)
        assert est * s <= 3.2 * (1 + 1e-12) and est * s > 3.15, (s, est)



def test_regional_pass_is_a_region_of_attraction() -> None:
    """PI2D on q'' = u + 4e4 q^3 (region_pi2d_quartic_escape.toml: it escapes from |q| = 0.02).
    Whenever LAS passes, the proven sublevel set {V <= c} must be a region of attraction: the loop
    is simulated (scipy, written here by hand from the law, not from the model) from points on its
    boundary, and -V' is sampled there."""
    import numpy as np
    import sympy as sp
    from scipy.integrate import solve_ivp

    status, _ = verdict("region_pi2d_quartic_escape.toml", "las-ball")
    if status != "pass":
        return
    claim = next(c for c in verify_spec(load_spec(HERE / "region_pi2d_quartic_escape.toml")).claims
                 if c.id == "las-ball")
    P = np.array([[float(sp.Rational(v)) for v in row] for row in claim.evidence["P"]])
    c = float(sp.Rational(claim.evidence["level"]))

    def loop(_t, x):  # x = (q~, q', theta, z) of Prop. 7; q_d = 0, u* = 0, qc = theta - B q
        q, dq, th, z = x
        return [dq, -10 * q - 5 * th + z + 4e4 * q**3, -20 * th + 20 * dq, -(q - th)]

    rng = np.random.default_rng(1)
    L = np.linalg.cholesky(P)
    u = rng.normal(size=(40, 4))
    u *= np.sqrt(c) / np.linalg.norm(u, axis=1, keepdims=True)
    for x0 in np.linalg.solve(L.T, u.T).T:
        assert -2 * x0 @ P @ np.array(loop(0, x0)) > 0
        path = solve_ivp(loop, [0, 60], x0, rtol=1e-9, atol=1e-14, t_eval=np.linspace(0, 60, 61)).y.T
        values = np.einsum("ni,ij,nj->n", path, P, path)
        assert values.max() <= c * (1 + 1e-9) and values[-1] < 1e-2 * c  # stays in {V <= c}, converges


def test_sampled_constants_are_on_the_optimistic_side(monkeypatch) -> None:
    """eps* / sigma* are refuted with the sampled constants, which must be optimistic: lambda_K at
    least lambda_min(sym K) and |K|^2 at most lambda_max(K'K). They were the proven bounds (the
    other side, ~1e-9 relative, up to 1e-3 when the float eigenvalue needs the larger slack). With
    the float eigenvalues forced off by 1e-4, the exact values 8 and 64 (K = Kd = 8) must still be
    bounded on the refuting side."""
    import numpy as np
    import sympy as sp

    from nlverify.theory.energy import global_pid as G
    from nlverify.theory.euler_lagrange.bounds import Bound

    spec = load_spec(HERE / "gpid_spring_eps_3_3.toml")
    bounds = {b: Bound(b, "upper", 1.0, 1.0, "test") for b in G.BOUND_NAMES}
    real = np.linalg.eigvalsh
    monkeypatch.setattr(np.linalg, "eigvalsh", lambda A: real(A) * (1 - 1e-4))
    c = G.constants_from(spec.model, bounds, sampled=True)
    assert c.lam_K >= 8 and c.norm2_K <= 64
    sound = G.constants_from(spec.model, bounds)
    assert sound.lam_K <= 8 and sound.norm2_K >= 64


def test_tomei_refutation_uses_optimistic_eigenvalues(monkeypatch) -> None:
    """gamma > gamma* fails only when gamma <= a LOWER bound of gamma*. The sampled gamma* read
    lambda_p, lambda_K off float eigenvalues: 1e-4 too small (forced here) made it 12.4251 > the
    true 12.4238 (tomei_skew_kd_gamma_12_3.toml, by hand), and gamma = 12.424, above the true
    gamma* but below the one of the looser sound d_M = 1.001 (12.4241), was refuted."""
    import numpy as np
    import sympy as sp

    from nlverify.theory.energy.adaptive_pd import gamma_star
    from nlverify.theory.energy.loop import numeric_gains
    from nlverify.theory.euler_lagrange.bounds import Bound

    # every float eigenvalue 1e-4 too small (the eigenvalues eigh proposes eigenvectors with too)
    real_eigvalsh, real_eigh = np.linalg.eigvalsh, np.linalg.eigh
    monkeypatch.setattr(np.linalg, "eigvalsh", lambda A: real_eigvalsh(A) * (1 - 1e-4))
    monkeypatch.setattr(np.linalg, "eigh", lambda A: (lambda w, v: (w * (1 - 1e-4), v))(*real_eigh(A)))
    spec = load_spec(HERE / "tomei_skew_kd_gamma_12_3.toml")
    model = spec.model
    k = numeric_gains(model)
    k["gamma"] = sp.Matrix([[sp.Rational("12.424")]])
    bounds = {"d_m": Bound("d_m", "lower", 1.0, 1.0, "test"), "d_M": Bound("d_M", "upper", 1.001, 1.0, "test"),
              "k_c": Bound("k_c", "upper", 0.0, 0.0, "test")}
    cond = gamma_star(model, k, bounds)
    assert cond.holds is not False, cond.detail
    k["gamma"] = sp.Matrix([[sp.Rational("12.423")]])  # below 12.42381: a true refutation
    assert gamma_star(model, k, bounds).holds is False
