"""Kelly's normalized PID (Eqs. (64)-(65)) on a region: theory/regions/normalized_pid.py, against hand
algebra and sampled properties of the certificate it returns."""

from __future__ import annotations

import numpy as np
import sympy as sp

from nlverify.claims.registry import lookup
from nlverify.pipeline import load_spec

SPEC = "specs/pendulum-pid-normalized.toml"


def _claim(path, claim_id, text=None, tmp_path=None):
    if text is not None:
        path = tmp_path / "pn.toml"
        path.write_text(text)
    spec = load_spec(path)
    claim = next(c for c in spec.claims if c.id == claim_id)
    return spec.model, lookup(claim.kind).check(spec.model, claim)


def test_the_loop_is_its_smooth_part_plus_a_quadratic_remainder():
    # by hand: v' = -eps ki y/(1 + |y|) = -eps ki y + eps ki y |y|/(1 + |y|), so the remainder is
    # eps ki y |y| / (1 + |y|), at most eps ki y^2 in size
    model = load_spec(SPEC).model
    from nlverify.model.closed_loop import close_loop
    from nlverify.model.el_control import build_controller

    loop = model.closed_loop
    smooth = close_loop(model.plant, build_controller(model.plant, model.controller.structure, linear=True))
    q = model.plant.structure.q[0]
    y = q - sp.Rational(1, 2)
    diff = [sp.simplify(model.numeric(a - b)) for a, b in zip(loop.f, smooth.f)]
    assert diff[:2] == [0, 0]
    assert sp.simplify(diff[2] - 10 * y * sp.Abs(y) / (1 + sp.Abs(y))) == 0


def test_regional_certificate_decreases_along_the_true_loop():
    model, f = _claim(SPEC, "regional")
    assert f.holds is True, f.reason
    P = np.array([[float(sp.Rational(v)) for v in row] for row in f.evidence["P"]])
    c = float(sp.Rational(f.evidence["level"]))
    loop = model.closed_loop
    X0 = np.array([float(model.numeric(x)) for x in loop.equilibrium])
    F = sp.lambdify(loop.states, [model.numeric(fi) for fi in loop.f], "numpy")
    L = np.linalg.cholesky(np.linalg.inv(P))
    rng = np.random.default_rng(2)
    for _ in range(4000):  # points of {e'Pe <= c}: e = sqrt(c) L z with |z| <= 1
        z = rng.normal(size=3)
        z *= rng.uniform(0.01, 1) ** (1 / 3) / np.linalg.norm(z)
        e = np.sqrt(c) * L @ z
        vdot = 2 * e @ P @ np.array(F(*(X0 + e)), dtype=float)
        assert vdot < 0


def test_unstable_integral_gain_never_passes(tmp_path):
    # the linearization loses stability at about 30.9 times ki = 10 (the gain claim's bracket)
    text = open(SPEC).read().replace("ki = [10]", "ki = [400]")
    _, f = _claim(None, "regional", text, tmp_path)
    assert f.holds is not True
    _, g = _claim(None, "linearization", text, tmp_path)
    assert g.holds is False


def test_gas_is_not_claimed_above_eps_star(tmp_path):
    # GAS comes from Kelly's function (tests/test_global_pid.py), for eps below eps* ~ 3.25 here
    text = (open(SPEC).read().replace('property = "LAS"\nregion = { ball = 0.1 }', 'property = "GAS"')
            .replace("eps = 1", "eps = 4"))
    _, f = _claim(None, "regional", text, tmp_path)
    assert f.holds is None and "not proven" in f.summary


def test_regional_certificate_is_the_proven_v_over_the_loop_states():
    # the typed certificate: V(X0 + e) = e'P e exactly, with the evidence's P and level
    from nlverify.budget import Budget
    from nlverify.interval.boxes import Region
    from nlverify.proof import Decrease
    from nlverify.theory.regions import prove_normalized_pid

    model = load_spec(SPEC).model
    proof = prove_normalized_pid(model, Region("ball", (0.1,)), Budget(20000, 200_000_000))
    assert proof.holds is True
    (cert,) = proof.certificates
    loop = model.closed_loop
    assert cert.decrease is Decrease.SUBLEVEL and cert.level == proof.level == sp.Rational(proof.evidence["level"])
    assert cert.states == tuple(loop.states)
    P = sp.Matrix([[sp.Rational(v) for v in row] for row in proof.evidence["P"]])
    X0 = [model.numeric(x) for x in loop.equilibrium]
    for e in ([sp.Rational(1, 20), -1, sp.Rational(2, 3)], [0, 0, 0]):
        at = {s: x0 + ei for s, x0, ei in zip(loop.states, X0, e)}
        assert sp.simplify(cert.V.xreplace(at) - (sp.Matrix(e).T * P * sp.Matrix(e))[0]) == 0
