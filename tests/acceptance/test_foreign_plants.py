"""Acceptance on Euler–Lagrange plants that are not in specs/: the expected verdict of every claim,
each justified by reasoning done independently of nlverify (hand algebra, exact eigenvalues,
dense sampling with our own numpy models of D and V), plus the bugs these plants exposed.

The specs live in tests/acceptance/specs/; a design that must never pass lives in
tests/specs/negative/ (picked up by tests/test_lyapunov_cases.py::test_negative_cases_never_pass).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "tests" / "acceptance" / "specs"

# spec -> claim id -> status. Why each verdict is right:
EXPECTED: dict[str, dict[str, str]] = {
    # Three uniform rods (Spong et al. formulas, D re-derived from COM Jacobians in
    # _three_link_D below): D > 0 everywhere (a physical inertia), sampled min eig 0.0022615, so a
    # sound d_m lies in (0, 0.0022615]; P1 holds for Christoffel C; R = 0 so the plant is passive
    # with H the energy; PD + gravity with Kp, Kd > 0 is GAS (Takegaki-Arimoto); the linearization
    # at the set-point is D s^2 + Kd s + Kp (gravity cancelled): Hurwitz.
    "three-link-pd-gravity.toml": {"structure": "pass", "bounds": "pass", "passive": "pass", "gains": "pass",
                                   "energy": "pass", "les": "pass", "sim": "pass"},
    # Prop. 5: Kp = diag(40, 30, 20) > k_g I needs k_g < 20: sampled k_g = 12.37 (sound bound 12.38).
    # LES: our own finite-difference Jacobian of the PID loop is Hurwitz. LAS on a ball: true (LES).
    "three-link-pid.toml": {"gains": "pass", "les": "pass", "energy": "pass"},
    # Point masses: det D = m2 l1^2 l2^2 (m1 + m2 sin^2 q2) > 0, so D > 0 with d_m = 0.06995 (at
    # q2 = 0, sampled). Prop. 7: 4 d_M / d_m = 4 * 1.929 / 0.06995 = 110.3 < B = 200, 4 k_g + 1 =
    # 85.4 < 120 (k_g sampled 21.10). The free plant is not GAS (undamped, and V has the upright
    # critical points), so expect = false passes.
    "point-mass-pi2d.toml": {"structure": "pass", "bounds": "pass", "gains": "pass", "les": "pass",
                             "free": "pass"},
    # Viscous friction F = diag(0.3, 0.2) q': output strictly passive with delta = 0.2 exactly
    # (dH/dt = u'y - 0.3 dq1^2 - 0.2 dq2^2). Prop. 6: Kp = diag(60, 40) > 21.10. Our own simulation
    # (scipy, our own model) converges, slowest mode -0.0799 (also our Jacobian's), so by t = 150
    # the error is below 1e-2 from every start in the box.
    "point-mass-friction-pid-saturated.toml": {"structure": "pass", "passive": "pass", "gains": "pass",
                                               "les": "pass", "energy": "pass", "sim": "pass"},
    # R = [[0.5, 0.1], [0.1, 0.3]]: eigenvalues 0.4 -+ sqrt(0.02) = 0.2586, 0.5414 >= delta = 0.2:
    # OSP. The free damped plant still has the upright equilibria: not GAS. Prop. 4: Kp - k_g =
    # 30 - 21.11 > 0 makes the shaped potential strongly convex: GAS (energy + LaSalle).
    "point-mass-damped-dirty-derivative.toml": {"structure": "pass", "passive": "pass", "free": "pass",
                                                "gains": "pass", "les": "pass", "energy": "pass"},
    # Polar arm, D = diag(I1 + m2 r^2, m2): > 0 for every real r (not only on the stroke), so
    # el_structure passes; on r in [0.2, 1]: d_m = 0.26, d_M = 1.7, k_c (Frobenius) = sqrt(2) m2 =
    # 2.1213 (the spectral value is m2 * 2/sqrt(3) = 1.7321), k_v = max(m1 lc1 + m2 r) g0 = 19.62.
    # V = (m1 lc1 + m2 r) g0 sin(th) is unbounded below for r in R: H is not a proven storage
    # function (inconclusive is right). PD + gravity only needs D(q) > 0 for all q: GAS.
    "polar-arm-pd-gravity.toml": {"structure": "pass", "bounds": "pass", "passive": "inconclusive",
                                  "gains": "pass", "energy": "pass", "les": "pass"},
    # Cart-pole, B = (1, 0): d_m at cos(th) = +-1 is 0.08141, k_c = m l = 0.18, k_g = k_v = m g0 l =
    # 1.7658. Free plant: every cart position is an equilibrium, not GAS. Prop. 4's shaping
    # condition fails (Hess V + B Kp B' = diag(4, m g0 l cos th) is indefinite at th = pi): fail.
    # GAS is false (the upright equilibrium (x_d, pi) exists), so the energy claim must not pass.
    # The linearization at the hanging set-point is Hurwitz (our Jacobian), simulation converges.
    "cart-pole-dirty-derivative.toml": {"structure": "pass", "bounds": "pass", "passive": "pass", "free": "pass",
                                        "gains": "fail", "energy": "inconclusive", "les": "pass", "sim": "pass"},
    # Acrobot (the point-mass arm, elbow torque only, B = (0, 1)), hanging set-point: D > 0 as above;
    # passive u -> dq2 (R = 0). Prop. 4's shaping: Hess V + B Kp B' has the (1, 1) entry
    # (m1 + m2) g0 l1 cos q1 + m2 g0 l2 cos(q1 + q2) = -19.62 at q1 = pi, q2 = 0 (plus its coupling):
    # not convex, fail. The upright equilibria exist, so GAS must not pass. Our own
    # finite-difference Jacobian: slowest eigenvalues -0.001095 (the undamped shoulder couples
    # weakly): Hurwitz; trajectories stay bounded (energy does not increase).
    "acrobot-dirty-derivative.toml": {"structure": "pass", "passive": "pass", "gains": "fail", "les": "pass",
                                      "energy": "inconclusive", "sim": "pass"},
    # Pendulum m = 0.5, l = 0.3, fv = 0.05: D = 0.045, k_g = k_v = 1.4715. Kelly: Kp = 5 > 1.4715;
    # linearization 0.045 s^3 + 0.55 s^2 + (5 + 1.4715 cos 1) s + 2 sigma: Hurwitz iff
    # sigma < 0.55 * 5.79505 / 0.09 = 35.41 (the reported bracket).
    "pendulum-light-pid-normalized.toml": {"gains": "pass", "les": "pass", "energy": "pass", "bounds": "pass"},
    # Tomei: gamma* = max((2 d_M + k_c/sqrt 2 + |K|^2/lambda_p)/lambda_K, 2 d_M/sqrt(lambda_p d_m))
    # = max((0.09 + 0.3025/5)/0.55, 0.09/sqrt(0.225)) = 0.2736 < gamma = 2, so Tomei's function is a
    # certificate (energy_lyapunov, default property "convergence": q~, q' -> 0 from every state).
    "pendulum-light-pd-adaptive.toml": {"gains": "pass", "les": "pass", "energy": "pass"},
    "pendulum-light-pd-observer.toml": {"gains": "pass", "les": "pass", "energy": "pass"},
    # Computed torque: e'' = -25 e - 10 e' (double root -5): globally exponentially stable.
    "pendulum-light-computed-torque.toml": {"gains": "pass", "les": "pass", "sim": "pass"},
    # Coulomb + viscous friction: dH/dt = u y - fv dq^2 - fc |dq| <= u y - 0.1 y^2: passive and OSP with
    # delta = fv = 1/10 exactly. The loop is discontinuous at dq = 0: no LaSalle for Filippov
    # solutions (energy inconclusive) and no linearization (les inconclusive), both with the reason.
    "pendulum-coulomb-pd-gravity.toml": {"passive": "pass", "osp": "pass", "energy": "inconclusive",
                                         "les": "inconclusive"},
    # Springs: Hess V = [[50, -20], [-20, 20]], eigenvalues 10 and 60: k_g = 60 exactly; k_v is
    # unbounded (linear spring): inconclusive with the reason. Undamped free plant: Props. 2/3 do not
    # apply (and it is not GAS): inconclusive. Kp = diag(80, 70) > 60 I: Prop. 5 holds.
    "springs-pid.toml": {"structure": "pass", "bounds": "pass", "bounds-kv": "inconclusive", "passive": "pass",
                         "free": "inconclusive", "gains": "pass", "les": "pass", "energy": "pass"},
    # Free chain with a damper on cart 2 only: Prop. 3 (see the spec's comment for the LaSalle
    # argument); R PSD so passive.
    "springs-free-partial-damping.toml": {"free": "pass", "passive": "pass"},
    # Constant D = [[2, 1/2], [1/2, 1]]: eigenvalues (3 -+ sqrt 2)/2 exactly, C = 0, k_g = 3,
    # k_v = sqrt(13). Prop. 6: Kp = diag(10, 8) > 3 I.
    "nondiagonal-inertia-pid-saturated.toml": {"structure": "pass", "bounds": "pass", "free": "pass",
                                               "gains": "pass", "les": "pass", "energy": "pass", "sim": "pass"},
}
SLOW = {"three-link-pid.toml", "three-link-pd-gravity.toml"}

_RESULTS: dict[str, object] = {}


def _design(spec: str):
    if spec not in _RESULTS:
        from nlverify.pipeline import verify_files

        _RESULTS[spec] = verify_files([SPECS / spec]).designs[0]
    return _RESULTS[spec]


def _claims(spec: str) -> dict:
    design = _design(spec)
    assert design.spec_error is None, design.spec_error
    return {c.id: c for c in design.claims}


@pytest.mark.parametrize("spec", [pytest.param(s, marks=pytest.mark.slow) if s in SLOW else s for s in EXPECTED])
def test_every_claim_has_its_independently_justified_verdict(spec):
    found = {i: c.status.label for i, c in _claims(spec).items()}
    assert found == EXPECTED[spec], {i: c.summary for i, c in _claims(spec).items() if found[i] != EXPECTED[spec][i]}


def test_every_acceptance_spec_is_listed():
    assert sorted(p.name for p in SPECS.glob("*.toml")) == sorted(EXPECTED)


# -- the bounds against our own dense sampling / exact values -----------------------------------
def _bounds(spec: str, claim: str = "bounds") -> dict:
    return dict(_claims(spec)[claim].evidence)


def _point_mass_D(q2, m1=1.5, m2=1.0, l1=0.6, l2=0.5):
    c = np.cos(q2)
    return np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c, m2 * l2**2 + m2 * l1 * l2 * c],
                     [m2 * l2**2 + m2 * l1 * l2 * c, m2 * l2**2]])


def test_point_mass_bounds_bracket_dense_sampling():
    b = _bounds("point-mass-pi2d.toml")
    eig = np.array([np.linalg.eigvalsh(_point_mass_D(t)) for t in np.linspace(0, 2 * np.pi, 4001)])
    assert 0 < b["d_m"] <= eig[:, 0].min() and eig[:, 0].min() - b["d_m"] < 1e-3
    assert b["d_M"] >= eig[:, 1].max() and b["d_M"] - eig[:, 1].max() < 3e-3
    # V's Hessian: a = (m1 + m2) g0 l1 = 14.715, c = m2 g0 l2 = 4.905 (c on every entry of s12)
    a, c = 2.5 * 9.81 * 0.6, 1.0 * 9.81 * 0.5
    grid = np.linspace(0, 2 * np.pi, 241)
    kg = kv = 0.0
    for t1 in grid:
        c1, c12 = np.cos(t1), np.cos(t1 + grid)
        s1, s12 = np.sin(t1), np.sin(t1 + grid)
        for h11, h, g1, g2 in zip(a * c1 + c * c12, c * c12, a * s1 + c * s12, c * s12):
            kg = max(kg, np.abs(np.linalg.eigvalsh(np.array([[h11, h], [h, h]]))).max())
            kv = max(kv, math.hypot(g1, g2))
    assert b["k_g"] >= kg and b["k_g"] - kg < 0.05
    assert b["k_v"] >= kv and b["k_v"] - kv < 0.05
    # k_c: C(q, y) = h [[-y2, -(y1 + y2)], [y1, 0]] with h = m2 l1 l2 sin q2: the Frobenius bound is
    # sqrt(3) * max|h| = sqrt(3) * 0.3 (and the spectral value is smaller)
    assert b["k_c"] >= math.sqrt(3) * 0.3 - 1e-12


def test_polar_arm_bounds_are_exact_on_the_stroke():
    b = _bounds("polar-arm-pd-gravity.toml")
    assert abs(b["d_m"] - 0.26) < 1e-6 and b["d_m"] <= 0.26
    assert abs(b["d_M"] - 1.7) < 1e-6 and b["d_M"] >= 1.7
    assert b["k_c"] >= 1.5 * 2 / math.sqrt(3)  # the spectral sup (y with y1^2 = 2/3)
    assert b["k_v"] >= (2 * 0.25 + 1.5 * 1.0) * 9.81 and b["k_v"] - 19.62 < 0.02
    # k_g: max over th, r of (|h11| + sqrt(h11^2 + 4 b^2 cos^2 th))/2, h11 = (a + b r) sin th
    th, r = np.meshgrid(np.linspace(0, 2 * np.pi, 2001), np.linspace(0.2, 1.0, 81))
    h11 = (0.5 + 1.5 * r) * 9.81 * np.sin(th)
    kg = ((np.abs(h11) + np.sqrt(h11**2 + 4 * (1.5 * 9.81 * np.cos(th)) ** 2)) / 2).max()
    assert b["k_g"] >= kg and b["k_g"] - kg < 0.03


def test_cart_pole_and_constant_inertia_bounds_exact():
    b = _bounds("cart-pole-dirty-derivative.toml")
    tr, det = 1.3 + 0.108, 1.3 * 0.108 - 0.18**2
    assert b["d_m"] <= (tr - math.sqrt(tr**2 - 4 * det)) / 2 < b["d_m"] + 1e-3
    assert b["k_c"] >= 0.18 and b["k_g"] >= 0.3 * 9.81 * 0.6 and b["k_v"] >= 0.3 * 9.81 * 0.6
    b = _bounds("nondiagonal-inertia-pid-saturated.toml")
    assert b["d_m"] <= (3 - math.sqrt(2)) / 2 and b["d_M"] >= (3 + math.sqrt(2)) / 2
    assert b["k_c"] == 0.0 and 3.0 <= b["k_g"] <= 3.003 and math.sqrt(13) <= b["k_v"] < math.sqrt(13) + 1e-3
    b = _bounds("springs-pid.toml")
    assert b["d_m"] <= 1 and b["d_M"] >= 2 and 60 <= b["k_g"] < 60 + 1e-6


# -- bug: d_m of an ill-conditioned three-link D never came out positive ----------------------
def _three_link_D(q2, q3, m=(1.2, 0.8, 0.4), l=(0.45, 0.35, 0.25)):
    """D from the centre-of-mass Jacobians of three uniform rods (our own derivation)."""
    th = np.cumsum([0.0, q2, q3])
    D = np.zeros((3, 3))
    for i in range(3):
        # d(COM_i)/dq_j: the links k < i contribute l_k, link i contributes l_i / 2, for j <= k
        J = np.zeros((2, 3))
        for j in range(i + 1):
            for k in range(j, i + 1):
                arm = l[k] / 2 if k == i else l[k]
                J[:, j] += arm * np.array([np.cos(th[k]), np.sin(th[k])])
        w = np.array([1.0 if j <= i else 0.0 for j in range(3)])
        D += m[i] * J.T @ J + m[i] * l[i] ** 2 / 12 * np.outer(w, w)
    return D


def test_three_link_d_m_is_positive_and_below_the_sampled_minimum():
    from nlverify.pipeline import load_spec
    from nlverify.theory.euler_lagrange.bounds import bound_d_m

    model = load_spec(SPECS / "three-link-pd-gravity.toml").model
    bound = bound_d_m(model.plant.structure, model.numeric)
    grid = np.linspace(0, 2 * np.pi, 181)
    sampled = min(np.linalg.eigvalsh(_three_link_D(a, b))[0] for a in grid for b in grid)
    assert 0.00225 < sampled < 0.00227  # our model: the arm's weakest direction
    # before the centred form: -0.0301 after 4000 boxes (el_structure inconclusive on a real arm)
    assert 0 < bound.value <= sampled


def test_centred_bound_is_sound_on_small_boxes():
    """The preconditioned centred form never goes above the true minimum eigenvalue of a box."""
    import sympy as sp
    from flint import arb

    from nlverify.interval.balls import ArbEvaluator
    from nlverify.interval.matrix import centred_min_eig_lower

    from nlverify.pipeline import load_spec

    model = load_spec(SPECS / "three-link-pd-gravity.toml").model
    q2, q3 = model.plant.structure.q[1:]
    D = sp.Matrix(model.numeric(sp.Matrix(model.plant.structure.D)))
    evals = [[ArbEvaluator(D[i, j], (q2, q3)) for j in range(3)] for i in range(3)]
    slopes = [[[ArbEvaluator(D.diff(x)[i, j], (q2, q3)) for j in range(3)] for i in range(3)] for x in (q2, q3)]
    rng = np.random.default_rng(7)
    for _ in range(30):
        c2, c3, w = rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi), rng.uniform(1e-3, 0.3)
        box = {q2: arb(c2 - w).union(arb(c2 + w)), q3: arb(c3 - w).union(arb(c3 + w))}
        lower = centred_min_eig_lower(box, evals, slopes)
        pts = np.linspace(-w, w, 9)
        true_min = min(np.linalg.eigvalsh(_three_link_D(c2 + a, c3 + b))[0] for a in pts for b in pts)
        assert lower <= true_min + 1e-12


# -- bug: D > 0 "for all q" proven from plant.ranges alone -------------------------------------
def test_structure_and_energy_do_not_rest_on_ranges():
    """D = diag(2 - r^2, 1) with r in [-1, 1] declared: D(r = 3) = diag(-7, 1). el_structure said
    "positive definite for all q" and energy_lyapunov proved GAS from the stroke's d_m."""
    from nlverify.pipeline import verify_files

    design = verify_files([ROOT / "tests" / "specs" / "negative" / "ranged-inertia-indefinite.toml"]).designs[0]
    found = {c.id: c.status.label for c in design.claims}
    assert found == {"structure": "fail", "gains": "fail", "energy": "inconclusive"}, found
    structure = next(c for c in design.claims if c.id == "structure")
    assert "at r = -3" in structure.summary  # the witness names its coordinate (was "q = [-3.0]")


def test_k_v_of_a_zero_potential_is_exactly_zero():
    from nlverify.pipeline import load_spec
    from nlverify.theory.euler_lagrange.bounds import bound_k_v

    model = load_spec(ROOT / "tests" / "specs" / "negative" / "ranged-inertia-indefinite.toml").model
    assert bound_k_v(model.plant.structure, model.numeric).value == 0.0  # V = 0 (was 3.1e-162)


def test_polar_arm_pd_gravity_is_not_refused_for_its_stroke():
    """D(q) > 0 for every r (Sylvester with real coordinates), and PD + gravity uses no bound over
    the stroke: the conditions were inconclusive 'on plant.ranges only' before."""
    c = _claims("polar-arm-pd-gravity.toml")
    assert c["gains"].status.label == "pass"
    assert c["structure"].status.label == "pass"


# -- bug: viscous friction gave no OSP delta ------------------------------------------------------
def test_viscous_friction_counts_as_damping_for_osp():
    c = _claims("point-mass-friction-pid-saturated.toml")["passive"]
    assert c.status.label == "pass" and "1/5" in c.summary  # delta = min(fv1, fv2) = 0.2 exactly


def test_coulomb_plus_viscous_friction_is_osp_with_the_viscous_delta():
    c = _claims("pendulum-coulomb-pd-gravity.toml")["osp"]
    assert c.status.label == "pass" and "1/10" in c.summary


def test_negative_viscous_friction_is_not_osp(tmp_path):
    text = (SPECS / "point-mass-friction-pid-saturated.toml").read_text()
    text = text.replace('friction = ["fv1*dq1", "fv2*dq2"]', 'friction = ["-fv1*dq1", "fv2*dq2"]')
    spec = tmp_path / "neg.toml"
    spec.write_text(text.split("[controller]")[0] + '[[claims]]\nid = "passive"\nkind = "passive"\nproperty = "osp"\n')
    from nlverify.pipeline import verify_files

    claim = verify_files([spec]).designs[0].claims[0]
    assert claim.status.label == "fail", claim.summary  # dH/dt = u'y + 0.3 dq1^2 - 0.2 dq2^2


@pytest.mark.slow
def test_three_link_bounds_bracket_our_sampling():
    b = _bounds("three-link-pd-gravity.toml")
    grid = np.linspace(0, 2 * np.pi, 91)
    eig = np.array([np.linalg.eigvalsh(_three_link_D(x, y)) for x in grid for y in grid])
    assert 0 < b["d_m"] <= eig[:, 0].min() and b["d_M"] >= eig[:, 2].max()
    # V = -a cos q1 - b cos(q1 + q2) - c cos(q1 + q2 + q3): |grad V| is largest with every sine 1
    a, bb, c = 9.81 * 0.45 * (0.6 + 0.8 + 0.4), 9.81 * 0.35 * (0.4 + 0.4), 9.81 * 0.4 * 0.125
    assert b["k_v"] >= math.sqrt((a + bb + c) ** 2 + (bb + c) ** 2 + c**2) - 1e-9
    # k_g: at q = 0 the Hessian is [[a+b+c, b+c, c], [b+c, b+c, c], [c, c, c]] (all cosines 1)
    H0 = np.array([[a + bb + c, bb + c, c], [bb + c, bb + c, c], [c, c, c]])
    assert b["k_g"] >= np.linalg.eigvalsh(H0).max()
    # k_c >= the spectral norm of C(q, y) that our own Christoffel symbols give (sampled: 0.2485)
    assert b["k_c"] >= 0.2485


# -- bug: EL spec errors pointed at plant.f, a key an EL spec does not have -----------------------
@pytest.mark.parametrize("spec, key, words", [
    # the pole cannot be held at 0.5 rad by a cart force: g(q_d) = (0, g0 sin 0.5) has a non-zero
    # unactuated row, so no constant input holds q_d
    ("cart-pole-unholdable-set-point.toml", "controller.q_d", "unactuated rows of g(q_d)"),
    # D = [[1, 1], [1, 1]] has det 0 everywhere: the message used to be "nan ... tiny but not provably 0"
    ("singular-inertia.toml", "plant.inertia", "D(q) is singular"),
])
def test_el_spec_errors_name_the_key_the_engineer_wrote(spec, key, words):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "nlverify", "check", f"tests/acceptance/bad/{spec}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert f": {key}: " in done.stderr and words in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
