"""Sign-symmetry reduction of the SOS programs (certify.symmetry): the exact GF(2) group against
hand derivations and brute force, block structure, and that certificates found with it are
proven by the exact check while false claims still never pass."""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from nlverify.certify.conditions import Region, Setup, build_program
from nlverify.certify.loop import loop_from_field
from nlverify.certify.search import search
from nlverify.certify.symmetry import SignGroup, loop_group, merge_blocks, sign_group, split_bases
from nlverify.certify.verify import verify_candidate


def chain(n: int):
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    f = []
    for i in range(n):
        nxt = xs[i + 1] ** 3 if i + 1 < n else 0
        prv = xs[i - 1] ** 3 if i > 0 else 0
        f.append(-xs[i] + sp.Rational(3, 10) * (nxt - prv))
    return loop_from_field(xs, f)


def field(*exprs):
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    xs = [x1, x2, x3][:len(exprs)]
    return loop_from_field(xs, [e(x1, x2, x3) for e in exprs])


def elements(group: SignGroup) -> set[tuple[int, ...]]:
    out = set()
    for t in itertools.product((0, 1), repeat=group.rank):
        s = 0
        for bit, g in zip(t, group.generators):
            if bit:
                s ^= g
        out.add(tuple(-1 if s >> i & 1 else 1 for i in range(group.n)))
    return out


def brute_force(loop) -> set[tuple[int, ...]]:
    """Independent truth: every sigma with f(sigma x) == sigma f(x), by substitution."""
    xs = sp.symbols(f"y0:{loop.n}")
    f = [sum((sp.Rational(str(c)) * sp.Mul(*[x**k for x, k in zip(xs, e)]) for e, c in fi.items()),
             sp.Integer(0)) for fi in loop.f]
    out = set()
    for sigma in itertools.product((1, -1), repeat=loop.n):
        sub = {x: s * x for x, s in zip(xs, sigma)}
        if all(sp.expand(fi.xreplace(sub) - s * fi) == 0 for fi, s in zip(f, sigma)):
            out.add(sigma)
    return out


# --- the group -----------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_chain_group_is_plus_minus_identity(n):
    # x_i' = -x_i + 0.3 (x_{i+1}^3 - x_{i-1}^3): the term x_{i+1}^3 in f_i needs s_{i+1} = s_i,
    # so all signs flip together: {I, -I}, order 2
    g = sign_group(chain(n).f, n)
    assert g.order == 2
    assert elements(g) == {tuple([1] * n), tuple([-1] * n)}


def test_hand_derived_two_state_group():
    # x1' = -x1 + x2^2: the term x2^2 in f1 needs sigma_1 = sigma_2^2 = 1; x2' = -x2 allows any
    # sigma_2: the group is {diag(1, 1), diag(1, -1)}
    loop = field(lambda x1, x2, x3: -x1 + x2**2, lambda x1, x2, x3: -x2)
    g = sign_group(loop.f, 2)
    assert elements(g) == {(1, 1), (1, -1)} == brute_force(loop)


def test_loop_without_symmetry_has_the_trivial_group():
    # x1' = -x1 + x2 ties sigma_1 = sigma_2; x2' = -x2 + x1^2 needs sigma_2 = 1
    loop = field(lambda x1, x2, x3: -x1 + x2, lambda x1, x2, x3: -x2 + x1**2)
    g = sign_group(loop.f, 2)
    assert g.trivial and g.order == 1 and elements(g) == {(1, 1)} == brute_force(loop)


@pytest.mark.parametrize("exprs", [
    (lambda a, b, c: -a**3 - a * c**2, lambda a, b, c: -b - a**2 * b, lambda a, b, c: -c + 3 * a**2 * c),
    (lambda a, b, c: -a + b * c, lambda a, b, c: -b + a * c, lambda a, b, c: -c + a * b),
    (lambda a, b, c: b, lambda a, b, c: -a - b + a**2 * c, lambda a, b, c: -c + a**3),
    (lambda a, b, c: -a + b**2 - c**2, lambda a, b, c: -b, lambda a, b, c: -c + b * c),
])
def test_group_equals_brute_force(exprs):
    loop = field(*exprs)
    assert elements(sign_group(loop.f, loop.n)) == brute_force(loop)


def test_subgroups_fixing_a_template_or_an_asymmetric_box():
    loop = field(lambda a, b, c: -a**3 - a * c**2, lambda a, b, c: -b - a**2 * b,
                 lambda a, b, c: -c + 3 * a**2 * c)
    assert sign_group(loop.f, 3).order == 8
    # a template with x1*x2 is fixed only by sigma_1 = sigma_2
    v0 = {(2, 0, 0): Fraction(1), (0, 2, 0): Fraction(1), (0, 0, 2): Fraction(1)}
    tpl = Setup("GAS", "template", template=(v0, (("u", {(1, 1, 0): Fraction(1)}),)))
    assert elements(loop_group(loop, tpl)) == {(1, 1, 1), (1, 1, -1), (-1, -1, 1), (-1, -1, -1)}
    # a box asymmetric in x3 forbids flipping x3
    box = Region(box=((Fraction(-1), Fraction(1)), (Fraction(-2), Fraction(2)), (Fraction(-1), Fraction(2))))
    las = Setup("LAS", "quadratic", region=box)
    assert elements(loop_group(loop, las)) == {(a, b, 1) for a in (1, -1) for b in (1, -1)}
    assert loop_group(loop, Setup("GAS", "sos", 2, symmetry=False)).trivial
    # a fixed V with x1^3 x2: sigma_1 sigma_2 = 1
    assert loop_group(loop, Setup("GAS", "sos"), fixed_v={(3, 1, 0): Fraction(1)}).order == 4


# --- blocks ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("setup", [Setup("GAS", "sos", 4), Setup("GAS", "sos", 4, sparsity="correlative")])
def test_blocks_partition_the_basis_and_pair_only_within_a_character(setup):
    loop = chain(4)
    plain, _ = build_program(loop, Setup("GAS", "sos", 4, sparsity=setup.sparsity, symmetry=False))
    prog, lay = build_program(loop, setup)
    g = lay.symmetry
    assert g.order == 2
    assert all(g.invariant(e) for e, _ in lay.v_vars)  # V only in invariant (even) monomials
    assert len(lay.v_vars) < len(plain.var_names)
    for con in prog.constraints:
        head = prog.grams[con.gram].name
        blocks = [gb.basis for gb in prog.grams if gb.name == head or gb.name.startswith(head + "#")]
        assert len(blocks) >= 2
        for b in blocks:  # every in-block product is invariant
            for a, c in itertools.product(b, b):
                assert g.invariant(a + c)
        if setup.sparsity == "none":  # the blocks partition the basis: disjoint, nothing lost
            rows = [tuple(r) for b in blocks for r in b]
            assert len(rows) == len(set(rows))
            # classes never mix: a product across blocks is not invariant
            for b1, b2 in itertools.combinations(blocks, 2):
                assert all(not g.invariant(a + c) for a in b1 for c in b2)
            # every monomial of the invariant polynomial is still reachable
            reach = {tuple(a + c) for b in blocks for a in b for c in b}
            assert {e for e in con.poly if any(v != 0 for v in con.poly[e].values())} <= reach


def test_split_keeps_every_monomial_of_a_basis_once():
    g = SignGroup(3, (0b011, 0b100))
    basis = np.array([e for e in itertools.product(range(3), repeat=3) if 0 < sum(e) <= 2])
    blocks = g.split(basis)
    assert sorted(map(tuple, np.concatenate(blocks))) == sorted(map(tuple, basis))
    for b in blocks:
        assert len({g.character(r) for r in b}) == 1
    assert split_bases(SignGroup(3), basis, []) is basis  # trivial group: untouched


def test_merge_blocks_is_block_diagonal():
    from flint import fmpq

    grams = {"s": (np.array([[1, 0]]), [[fmpq(2)]]),
             "s#1": (np.array([[0, 1], [0, 2]]), [[fmpq(1), fmpq(1, 2)], [fmpq(1, 2), fmpq(3)]])}
    merged = merge_blocks(grams, ["s"])
    basis, Q = merged["s"]
    assert list(merged) == ["s"] and basis.tolist() == [[1, 0], [0, 1], [0, 2]]
    assert Q == [[2, 0, 0], [0, 1, fmpq(1, 2)], [0, fmpq(1, 2), 3]]


# --- certificates ----------------------------------------------------------------------------------


def _recheck(loop, found, **change):
    from dataclasses import replace

    setup = replace(found.setup, **change)
    return verify_candidate(loop, setup, found.candidate, project=False)


@pytest.mark.solver
@pytest.mark.parametrize("relaxation,sparsity", [("sos", "none"), ("sos", "correlative"), ("sdsos", "none"),
                                                  ("dsos", "none")])
def test_symmetric_certificates_are_proven_by_the_exact_check(relaxation, sparsity):
    loop = chain(3)
    out = search(loop, Setup("GAS", "sos", 4, relaxation, sparsity=sparsity))
    assert out.found is not None, out.attempts
    assert out.found.extra["symmetry"].startswith("sign symmetry: group of order 2^1 = 2")
    grams = out.found.candidate.grams
    assert any("#" in k for k in grams)  # several blocks per condition
    # the stored-certificate path (no projection), with and without the reduction in the re-check
    assert _recheck(loop, out.found).ok
    assert _recheck(loop, out.found, symmetry=False).ok


@pytest.mark.solver
def test_demo2_and_the_level_set_multiplier(tmp_path):
    from nlverify.certify.certificate import certificate_data, read_certificate, write_certificate

    loop = field(lambda a, b, c: -a**3 - a * c**2, lambda a, b, c: -b - a**2 * b,
                 lambda a, b, c: -c + 3 * a**2 * c - 3 * c / (c**2 + 1))
    out = search(loop, Setup("GAS", "sos", 2))
    assert out.found is not None and "order 2^3 = 8" in out.found.extra["symmetry"]
    assert _recheck(loop, out.found).ok
    # van der Pol in reverse time: LAS on a level set; s's blocks come back as one matrix
    x1, x2 = sp.symbols("x1 x2", real=True)
    vdp = loop_from_field([x1, x2], [-x2, x1 + (x1**2 - 1) * x2])
    out = search(vdp, Setup("LAS", "quadratic", 2, region=Region(estimate=True)))
    assert out.found is not None and "symmetry" in out.found.extra
    assert "decrease.s" in out.found.candidate.grams
    assert not any(k.startswith("decrease.s#") for k in out.found.candidate.grams)
    # the JSON artifact round trip verifies unchanged
    path = tmp_path / "c.json"
    write_certificate(path, certificate_data("roa", "x.toml", vdp, out.found.setup, out.found.candidate,
                                             "level", list(out.found.verdict.facts), out.found.extra))
    _, cand = read_certificate(path)
    assert verify_candidate(vdp, out.found.setup, cand, project=False).ok


@pytest.mark.solver
@pytest.mark.parametrize("case", ["cubic", "small-roa", "vdp-gas"])
def test_false_claims_never_pass_with_symmetry(case):
    x1, x2 = sp.symbols("x1 x2", real=True)
    if case == "cubic":  # x' = x^3 (and a stable companion state): unstable
        loop = loop_from_field([x1, x2], [x1**3, -x2])
    elif case == "small-roa":  # Hurwitz linearization, ROA |x1| < 1: not GAS
        loop = loop_from_field([x1, x2], [-x1 + x1**3, -x2])
    else:  # van der Pol in reverse time: LAS, not GAS
        loop = loop_from_field([x1, x2], [-x2, x1 + (x1**2 - 1) * x2])
    assert not sign_group(loop.f, 2).trivial
    for degree in (2, 4):
        out = search(loop, Setup("GAS", "sos", degree))
        assert out.found is None, out.found and out.found.verdict.facts


def test_tampered_block_diagonal_certificate_is_refused():
    """The exact judge, not the split, decides: an indefinite block fails even when the identity holds."""
    from flint import fmpq

    from nlverify.certify.verify import Candidate

    loop = field(lambda x1, x2, x3: -x1, lambda x1, x2, x3: -x2)
    setup = Setup("GAS", "sos", 2)
    # V = x1^2 + x2^2, -V' = 2x1^2 + 2x2^2; phi's 1/2 each: blocks [x1] and [x2] (characters differ)
    half = fmpq(1, 2)
    v = {(2, 0): Fraction(1), (0, 2): Fraction(1)}
    values = {"phi_V[0][1]": half, "phi_V[1][1]": half, "phi_dot[0][1]": half, "phi_dot[1][1]": half}
    good = {"positivity.gram": (np.array([[1, 0]]), [[half]]), "positivity.gram#1": (np.array([[0, 1]]), [[half]]),
            "decrease.gram": (np.array([[1, 0]]), [[fmpq(3, 2)]]),
            "decrease.gram#1": (np.array([[0, 1]]), [[fmpq(3, 2)]])}
    assert verify_candidate(loop, setup, Candidate(v, values, good), project=False).ok
    bad = dict(good)
    bad["decrease.gram"] = (np.array([[1, 0]]), [[fmpq(-1)]])
    bad["decrease.gram#1"] = (np.array([[0, 1], [1, 0]]), [[fmpq(3, 2), 0], [0, fmpq(5, 2)]])
    verdict = verify_candidate(loop, setup, Candidate(v, values, bad), project=False)
    assert not verdict.ok and "not PSD" in " ".join(verdict.problems)


def test_project_affine_is_the_exact_minimum_norm_correction_per_component():
    from flint import fmpq

    from nlverify.exact.gram import project_affine

    F = Fraction
    # c0 = c1 (a component of two variables), c2 + 2 c3 = 1 (another), c4 untouched
    rows = [{0: F(1), 1: F(-1)}, {2: F(1), 3: F(2)}]
    values = [fmpq(1), fmpq(3), fmpq(1), fmpq(1), fmpq(7)]
    out = project_affine(rows, [F(0), F(1)], values)
    # hand: c0 = c1 = 2 (the mean); (1, 1) - (2/5)(1, 2) = (3/5, 1/5)
    assert out == [2, 2, fmpq(3, 5), fmpq(1, 5), 7]
    # a component that already holds is left exactly as it was
    assert project_affine(rows, [F(0), F(3)], [fmpq(2), fmpq(2), fmpq(1), fmpq(1), fmpq(0)]) == [2, 2, 1, 1, 0]
    # dependent rows are handled (rank 1)
    assert project_affine([{0: F(1)}, {0: F(2)}], [F(1), F(2)], [fmpq(0)]) == [1]


@pytest.mark.solver
@pytest.mark.parametrize("relaxation", ["sos", "sdsos", "dsos"])
@pytest.mark.parametrize("symmetry", [True, False])
def test_direct_clarabel_form_matches_the_cvxpy_model(relaxation, symmetry):
    """The hand-written standard form and cvxpy's compilation are one convex program: the same
    optimal trace, the same feasibility verdict, both satisfying the coefficient matching."""
    from nlverify.certify.program import assemble
    from nlverify.certify.sdp import solve

    loop = chain(3)
    prog, lay = build_program(loop, Setup("GAS", "sos", 4, relaxation, symmetry=symmetry))
    prog.inequalities = [({k: Fraction(1) for k in grp}, Fraction(1)) for grp in
                         [ks for phi in lay.phi.values() for ks in phi]]
    data = assemble(prog)
    direct = solve(prog, data, margin=0.0, relaxation=relaxation)
    model = solve(prog, data, margin=0.0, relaxation=relaxation, backend="cvxpy")
    assert direct.usable and model.usable, (direct.status, model.status)

    def trace(res):
        return sum(float(np.trace(Q)) for Q in res.grams)

    assert abs(trace(direct) - trace(model)) <= 1e-4 * max(1.0, trace(model))
    for res in (direct, model):
        vec = np.concatenate([Q.reshape(-1, order="F") for Q in res.grams if Q.size])
        lhs = data.A_g @ vec - data.A_c @ res.values
        assert np.max(np.abs(lhs - data.b)) < 1e-6
        for Q in res.grams:
            assert np.allclose(Q, Q.T)
            if len(Q):
                assert np.linalg.eigvalsh(Q)[0] > -1e-7
    # an infeasible program is infeasible for both
    x1 = sp.symbols("x1", real=True)
    bad = loop_from_field([x1], [x1**3])
    prog, lay = build_program(bad, Setup("GAS", "sos", 4, relaxation, symmetry=symmetry))
    prog.inequalities = [({k: Fraction(1) for k in grp}, Fraction(1)) for grp in
                         [ks for phi in lay.phi.values() for ks in phi]]
    data = assemble(prog)
    assert not solve(prog, data, margin=0.0, relaxation=relaxation).usable
    assert not solve(prog, data, margin=0.0, relaxation=relaxation, backend="cvxpy").usable


@pytest.mark.solver
@pytest.mark.parametrize("relaxation", ["sos", "sdsos", "dsos"])
def test_direct_form_with_a_margin_matches_the_cvxpy_model(relaxation):
    from nlverify.certify.program import assemble
    from nlverify.certify.sdp import solve

    loop = field(lambda a, b, c: -a**3 - a * c**2, lambda a, b, c: -b - a**2 * b,
                 lambda a, b, c: -c + 3 * a**2 * c - 3 * c / (c**2 + 1))
    prog, lay = build_program(loop, Setup("GAS", "sos", 2, relaxation, symmetry=False))
    prog.inequalities = [({k: Fraction(1) for k in grp}, Fraction(1)) for grp in
                         [ks for phi in lay.phi.values() for ks in phi]]
    data = assemble(prog)
    runs = [solve(prog, data, margin=1e-3, relaxation=relaxation, backend=b) for b in ("clarabel", "cvxpy")]
    assert [r.usable for r in runs] in ([True, True], [False, False])
    if runs[0].usable:
        t = [sum(float(np.trace(Q)) for Q in r.grams) for r in runs]
        assert abs(t[0] - t[1]) <= 1e-4 * max(1.0, t[1])
        for r in runs:  # the margin holds: every block >= 1e-3 I (up to solver tolerance)
            assert all(np.linalg.eigvalsh(Q)[0] > 1e-3 - 1e-6 for Q in r.grams if len(Q) and relaxation == "sos")


def test_block_projection_is_exact_and_matches_hand_algebra():
    from flint import fmpq

    from nlverify.exact.gram import gram_polynomial, project_grams

    # blocks [x] and [y, x y] for target 2 x^2 + 3 y^2 + x^2 y^2 + x y^2 (rounded Grams slightly off)
    b1, b2 = np.array([[1, 0]]), np.array([[0, 1], [1, 1]])
    Q1 = [[fmpq(19, 10)]]
    Q2 = [[fmpq(3), fmpq(1, 10)], [fmpq(0), fmpq(1)]]
    target = {(2, 0): fmpq(2), (0, 2): fmpq(3), (2, 2): fmpq(1), (1, 2): fmpq(1)}
    P1, P2 = project_grams([(b1, Q1), (b2, Q2)], target)
    # x^2: only Q1 -> 2. x y^2 is fed by the two off-diagonal entries (1/20 each after exact
    # symmetrization): the residual 1 - 1/10 is shared equally, 1/20 + 9/20 = 1/2 each
    assert P1 == [[2]] and P2 == [[3, fmpq(1, 2)], [fmpq(1, 2), 1]]
    assert all(isinstance(x, type(fmpq(1))) for row in P1 + P2 for x in row)
    total = gram_polynomial(b1, P1)
    for e, v in gram_polynomial(b2, P2).items():
        total[e] = total.get(e, fmpq(0)) + v
    assert {e: v for e, v in total.items() if v} == target


SPEC = """
[design]
name = "sym-chain"
title = "the three-state chain, degree-4 SOS"

[plant]
kind = "ode"
states = ["x1", "x2", "x3"]
f = ["-x1 + 0.3*x2**3", "-x2 + 0.3*(x3**3 - x1**3)", "-x3 - 0.3*x2**3"]

[[claims]]
id = "gas"
kind = "lyapunov"
property = "GAS"
method = "sos"
degree = 4
certificate = "c/gas.json"
"""


@pytest.mark.solver
def test_spec_evidence_certify_and_recheck_with_symmetry(tmp_path):
    """Through the real entry points: the evidence names the group, the certificate file written
    by certify (block-named Grams) re-checks with no solver, and an edited number is caught."""
    import json

    from nlverify.claims.lyapunov import certify_spec
    from nlverify.pipeline import verify_files
    from nlverify.pipeline import load_spec

    spec = tmp_path / "chain.toml"
    spec.write_text(SPEC)
    claims = verify_files([spec]).designs[0].claims
    gas = claims[0]
    assert gas.status.label == "pass"
    assert gas.evidence["symmetry"].startswith("sign symmetry: group of order 2^1 = 2")
    assert "sign symmetry: group of order 2^1" in gas.summary
    results = certify_spec(load_spec(spec))
    assert results and results[0].ok, results
    data = json.loads((tmp_path / "c" / "gas.json").read_text())
    assert any("#" in name for name in data["grams"])
    assert "sign symmetry" in data["search"]["symmetry"]
    rechecked = verify_files([spec]).designs[0].claims[0]
    assert rechecked.status.label == "pass" and "stored certificate" in rechecked.summary
    # an edited number (a phi coefficient) breaks the exact identity of its condition
    key = sorted(data["values"])[0]
    data["values"][key] = str(Fraction(data["values"][key]) + 1)
    (tmp_path / "c" / "gas.json").write_text(json.dumps(data))
    edited = verify_files([spec]).designs[0].claims[0]
    assert edited.status.label == "fail"
