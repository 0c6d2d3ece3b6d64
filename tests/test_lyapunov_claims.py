"""The lyapunov claim on small designs with textbook answers (in-process, real solver)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nlverify.pipeline import verify_files

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.solver

HEAD = """[design]
name = "t"

[plant]
kind = "ode"
states = [{states}]
f = [{f}]
"""


def spec(tmp_path: Path, states: str, f: str, claim: str) -> Path:
    path = tmp_path / "t.toml"
    path.write_text(HEAD.format(states=states, f=f) + "\n[[claims]]\nid = \"c\"\nkind = \"lyapunov\"\n" + claim)
    return path


def result(path: Path):
    design = verify_files([path]).designs[0]
    assert design.spec_error is None, design.spec_error
    return design.claims[0]


def test_energy_function_needs_lasalle_and_gets_it(tmp_path):
    # x1' = x2, x2' = -x1^3 - x2 with V = x1^4/4 + x2^2/2: V' = -x2^2 (semidefinite). On {x2 = 0}
    # invariance forces x1^3 = 0: LaSalle proves GAS (Khalil, Example 4.8 style).
    c = result(spec(tmp_path, '"x1", "x2"', '"x2", "-x1**3 - x2"',
                    'property = "GAS"\nmethod = "template"\ntemplate = "x1**4/4 + x2**2/2"\n'))
    assert c.status.label == "pass", c.summary
    assert c.evidence["decrease"] == "lasalle"


def test_lasalle_does_not_close_when_the_invariant_set_is_larger(tmp_path):
    # x1' = -x1, x2' = 0: V = x1^2 + x2^2 has V' = -2 x1^2, and {x1 = 0} is invariant (not AS)
    c = result(spec(tmp_path, '"x1", "x2"', '"-x1", "0"',
                    'property = "GAS"\nmethod = "template"\ntemplate = "x1**2 + x2**2"\n'))
    assert c.status.label != "pass"


def test_a_wrong_template_is_not_a_certificate(tmp_path):
    # x' = -x + y, y' = -y: V = x^2 + y^2 has V' = -2x^2 + 2xy - 2y^2 < 0: passes; V = x^2 - y^2 does not
    ok = result(spec(tmp_path, '"x", "y"', '"-x + y", "-y"',
                     'property = "exponential"\nmethod = "template"\ntemplate = "x**2 + y**2"\n'))
    assert ok.status.label == "pass"
    bad = result(spec(tmp_path, '"x", "y"', '"-x + y", "-y"',
                      'property = "GAS"\nmethod = "template"\ntemplate = "x**2 - y**2"\n'))
    assert bad.status.label != "pass"


def test_template_unknowns_are_found(tmp_path):
    # x' = -x + 2y, y' = -y: V = x^2 + p y^2 needs -V' = 2x^2 - 4xy + 2p y^2 > 0, i.e. p > 1
    c = result(spec(tmp_path, '"x", "y"', '"-x + 2*y", "-y"',
                    'property = "GAS"\nmethod = "template"\ntemplate = "x**2 + p*y**2"\nunknowns = ["p"]\n'))
    assert c.status.label == "pass", c.summary
    from fractions import Fraction

    assert Fraction(c.evidence["unknowns"]["p"]) > 1


def test_van_der_pol_ball_beyond_the_limit_cycle_is_not_certified(tmp_path):
    # the reverse-time Van der Pol limit cycle crosses the x1 axis near |x1| = 2: no ball of radius 2.5
    c = result(spec(tmp_path, '"x1", "x2"', '"-x2", "x1 + (x1**2 - 1)*x2"',
                    'property = "LAS"\nregion = { ball = 2.5 }\n'))
    assert c.status.label != "pass"


def test_trigonometric_dynamics_are_inconclusive_with_the_reason(tmp_path):
    c = result(spec(tmp_path, '"q", "w"', '"w", "-sin(q) - w"', 'property = "GAS"\n'))
    assert c.status.label == "inconclusive"
    assert "sin" in c.evidence["reason"]


def test_unstable_linearization_is_disproven(tmp_path):
    c = result(spec(tmp_path, '"x", "y"', '"x + y**2", "-y"', 'property = "LAS"\n'))
    assert c.status.label == "fail" and "positive real eigenvalue" in c.summary


def test_spec_errors_for_bad_options(tmp_path):
    for claim, needle in [('property = "GAS"\nregion = { ball = 1 }\n', "region applies"),
                          ('property = "GAS"\nmethod = "sos"\ndegree = 3\n', "odd"),
                          ('property = "LAS"\nregion = { ball = 1, estimate = true }\n', "exactly one"),
                          ('property = "GAS"\nmethod = "template"\ntemplate = "a*a*x**2"\nunknowns = ["a"]\n',
                           "linearly")]:
        path = spec(tmp_path, '"x"', '"-x"', claim)
        design = verify_files([path]).designs[0]
        assert design.spec_error is not None and needle in design.spec_error, (claim, design.spec_error)


def test_exponential_certificate_with_quartic_phi_is_refused(tmp_path):
    from nlverify.certify.conditions import Setup
    from nlverify.certify.loop import loop_from_field
    from nlverify.certify.search import search
    from nlverify.certify.verify import Candidate, verify_candidate
    import sympy as sp

    x = sp.Symbol("x", real=True)
    loop = loop_from_field([x], [-x])
    found = search(loop, Setup("exponential", "quadratic")).found
    assert found is not None
    values = dict(found.candidate.values)
    values["phi_dot[0][2]"] = values.pop("phi_dot[0][1]")
    forged = Candidate(found.candidate.v_terms, values, found.candidate.grams)
    assert not verify_candidate(loop, found.setup, forged, project=False).ok


def test_certify_command_exit_codes(tmp_path):
    good = spec(tmp_path, '"x"', '"-x**3"',
                'property = "GAS"\nmethod = "sos"\ndegree = 4\ncertificate = "c/x.json"\n')
    out = subprocess.run([sys.executable, "-m", "nlverify", "certify", str(good)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    data = json.loads((tmp_path / "c" / "x.json").read_text())
    assert data["closed_loop"]["sha256"] and data["V"]["terms"]
    bad = tmp_path / "b.toml"
    bad.write_text(good.read_text().replace('"-x**3"', '"x**3"'))
    out = subprocess.run([sys.executable, "-m", "nlverify", "certify", str(bad)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "FAILED" in out.stdout


def test_shifted_equilibrium_and_a_local_template(tmp_path):
    # x' = -(x - 1) + (x - 1)^3 about x = 1: error e = x - 1, e' = -e + e^3; V = (x - 1)^2 proves
    # {V <= c} in the ROA for c < 1 (ROA of e is (-1, 1))
    path = tmp_path / "t.toml"
    path.write_text(HEAD.format(states='"x"', f='"-(x - 1) + (x - 1)**3"') + 'equilibrium = [1]\n'
                    '\n[[claims]]\nid = "c"\nkind = "lyapunov"\nproperty = "LAS"\nmethod = "template"\n'
                    'template = "(x - 1)**2"\nregion = { estimate = true }\n')
    c = result(path)
    assert c.status.label == "pass", c.summary
    from fractions import Fraction

    level = Fraction(c.evidence["level"])
    assert Fraction(9, 10) < level < 1  # true answer: c -> 1
    assert "error coordinates" in c.evidence["coordinates"]


def test_las_without_a_hurwitz_linearization_uses_a_higher_degree_v(tmp_path):
    # x' = -x^3: linearization 0 (no quadratic proof), V = x^2 works globally (V' = -2 x^4)
    c = result(spec(tmp_path, '"x"', '"-x**3"', 'property = "LAS"\nmethod = "sos"\ndegree = 2\n'))
    assert c.status.label == "pass" and "global" in c.summary
    q = result(spec(tmp_path, '"x"', '"-x**3"', 'property = "LAS"\nmethod = "quadratic"\n'))
    assert q.status.label != "pass"


def test_correlative_sparsity_certifies_the_chain_and_its_file_rechecks(tmp_path):
    # x_i' = -x_i + 0.3 (x_{i+1}^3 - x_{i-1}^3): V = sum x_i^4 gives V' = -4 sum x_i^4 (the cubic
    # couplings telescope), so a clique-sparse quartic certificate exists
    n = 4
    states = ", ".join(f'"x{i}"' for i in range(1, n + 1))
    f = []
    for i in range(1, n + 1):
        nxt = f" + 3/10*x{i + 1}**3" if i < n else ""
        prv = f" - 3/10*x{i - 1}**3" if i > 1 else ""
        f.append(f'"-x{i}{nxt}{prv}"')
    path = spec(tmp_path, states, ", ".join(f), 'property = "GAS"\nmethod = "sos"\ndegree = 4\n'
                'sparsity = "correlative"\ncertificate = "chain.json"\n')
    from nlverify.claims.lyapunov import certify_spec
    from nlverify.pipeline import load_spec

    assert [r.ok for r in certify_spec(load_spec(path))] == [True]
    data = json.loads((tmp_path / "chain.json").read_text())
    assert any("#" in name for name in data["grams"])  # several blocks
    c = result(path)
    assert c.status.label == "pass" and "stored" in c.summary


def test_lasalle_on_an_eight_state_chain(tmp_path):
    # Four masses in a row, a spring p1^2/2 to the wall, unit springs between neighbours, damping
    # v4 + v4^3 on the last mass only: V = U + |v|^2/2 has V' = -v4^2 - v4^4. On {v4 = 0} the
    # chain's equations force p4 = p3, then v3 = 0, ... down to p1 = 0 — which takes Lie
    # derivatives up to order 7, on 8 states (beyond the old 6-state, order-3 limits).
    f = ('"v1", "v2", "v3", "v4", "-p1 - (p1 - p2)", "-(p2 - p1) - (p2 - p3)", '
         '"-(p3 - p2) - (p3 - p4)", "-(p4 - p3) - v4 - v4**3"')
    template = "p1**2/2 + ((p1 - p2)**2 + (p2 - p3)**2 + (p3 - p4)**2)/2 + (v1**2 + v2**2 + v3**2 + v4**2)/2"
    c = result(spec(tmp_path, '"p1", "p2", "p3", "p4", "v1", "v2", "v3", "v4"', f,
                    f'property = "GAS"\nmethod = "template"\ntemplate = "{template}"\n'))
    assert c.status.label == "pass", c.summary
    assert c.evidence["decrease"] == "lasalle"


def test_lasalle_on_an_eight_state_chain_with_a_free_mode(tmp_path):
    # The same chain without the wall spring: the whole chain can drift (p_i = const, all equal),
    # an invariant set in {V' = 0} besides the origin — never GAS.
    f = ('"v1", "v2", "v3", "v4", "-(p1 - p2)", "-(p2 - p1) - (p2 - p3)", '
         '"-(p3 - p2) - (p3 - p4)", "-(p4 - p3) - v4"')
    template = "((p1 - p2)**2 + (p2 - p3)**2 + (p3 - p4)**2)/2 + (v1**2 + v2**2 + v3**2 + v4**2)/2"
    c = result(spec(tmp_path, '"p1", "p2", "p3", "p4", "v1", "v2", "v3", "v4"', f,
                    f'property = "GAS"\nmethod = "template"\ntemplate = "{template}"\n'))
    assert c.status.label != "pass"


def test_the_proven_certificate_reaches_the_simulation_cross_check_as_an_object(tmp_path):
    # a shifted equilibrium: x1' = -(x1 - 1), x2' = -x2 + (x1 - 1)^2 has its rest point
    # at (1, 0); the SOS V lives in e = X - X0, and the certificate handed over must be V(X - X0)
    import sympy as sp

    path = tmp_path / "t.toml"
    path.write_text(HEAD.format(states='"x1", "x2"', f='"-(x1 - 1)", "-x2 + (x1 - 1)^2"')
                    + 'equilibrium = [1, 0]\n'
                    + '\n[[claims]]\nid = "c"\nkind = "lyapunov"\nproperty = "GAS"\nmethod = "sos"\ndegree = 4\n'
                    + '\n[[claims]]\nid = "sim"\nkind = "simulation"\nexpect = "converges"\nt_final = 20.0\n'
                    + 'initial = { random = 8, box = [[-2, 4], [-3, 3]], seed = 2 }\n')
    design = verify_files([path]).designs[0]
    lyap, sim = design.claims
    assert lyap.status.label == "pass", lyap.summary
    (cert,) = lyap.certificates
    x1, x2 = cert.states
    assert cert.level is None and cert.claim == "c"
    # V(X0) = 0 exactly and V > 0 at a point away from it: the V of the error coordinates, moved back
    assert cert.V.xreplace({x1: 1, x2: 0}) == 0 and cert.V.xreplace({x1: 2, x2: 1}) > 0
    assert sp.Poly(cert.V, x1, x2).total_degree() <= 4
    assert sim.status.label == "pass" and sim.evidence["cross_check_c"]["verdict"].startswith("consistent")
