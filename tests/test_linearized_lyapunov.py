"""``linearized_lyapunov``: against hand-derived gains, Lyapunov matrices and coordinates.

Truth used here: the flexible-joint spec's outer loop v = -(16 z1 + 32 z2 + 24 z3 + 8 z4), i.e.
(s + 2)^4 (derived in specs/flexible-joint.toml); z1..z4 of Eqs. (29)-(32) derived by hand; the
2x2 Lyapunov equation for A = [[0, 1], [-1, -2]] solved by hand: P = [[3/2, 1/2], [1/2, 1/2]].
"""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

from nlverify.errors import SpecError
from nlverify.symbols.names import symbol
from nlverify.pipeline import verify_files
from nlverify.symbols.parse import parse_expression
from nlverify.pipeline import load_spec
from nlverify.theory.feedback_linearization.affine_system import AffineSystem
from nlverify.theory.feedback_linearization.linearized_certificate import (
    linearized_certificate,
    lyapunov_matrix,
    triangular_diffeomorphism,
)

ROOT = Path(__file__).resolve().parent.parent
x1, x2, x3, x4 = (symbol(f"x{i}") for i in range(1, 5))
I, J, m, g0, l, k = (symbol(s) for s in ("I", "J", "m", "g0", "l", "k"))


def _claims(path: Path) -> dict:
    report = verify_files([path])
    return {c.id: c for c in report.designs[0].claims}


def test_lyapunov_matrix_by_hand():
    A = sp.Matrix([[0, 1], [-1, -2]])
    assert lyapunov_matrix(A) == sp.Matrix([[sp.Rational(3, 2), sp.Rational(1, 2)],
                                            [sp.Rational(1, 2), sp.Rational(1, 2)]])
    # a center: A^T P + P A = -I has no solution (A and -A^T share the eigenvalues +-i)
    assert lyapunov_matrix(sp.Matrix([[0, 1], [-1, 0]])) is None


def test_flexible_joint_is_gas_in_x():
    claim = _claims(ROOT / "specs" / "flexible-joint.toml")["gas"]
    assert claim.status.label == "pass"
    ev = claim.evidence
    assert ev["K"] == ["16", "32", "24", "8"]
    assert ev["in_z"] == "GAS" and ev["in_x"] == "GAS"
    P = sp.Matrix([[sp.Rational(e) for e in row] for row in ev["P"]])
    A = sp.Matrix([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-16, -32, -24, -8]])
    assert A.T * P + P * A == -sp.eye(4)
    assert P == P.T and all(P[:i, :i].det() > 0 for i in range(1, 5))  # Sylvester, independent of LDL^T
    # V in spec syntax equals S(x)^T P S(x) with z of Eqs. (29)-(32), derived by hand
    names = {s.name: s for s in (x1, x2, x3, x4, I, J, m, g0, l, k)}
    V = parse_expression(ev["V"], names)
    a = m * g0 * l / I
    z = sp.Matrix([x1, x2, -a * sp.sin(x1) - (k / I) * (x1 - x3), -a * x2 * sp.cos(x1) - (k / I) * (x2 - x4)])
    values = {I: 1, J: 1, m: 1, g0: sp.Rational(981, 100), l: 1, k: 100}
    assert sp.expand((V - (z.T * P * z)[0, 0]).xreplace(values)) == 0
    assert "triangular" in ev["diffeomorphism"]


def test_controller_without_the_cancelling_term_does_not_pass():
    claim = _claims(ROOT / "tests" / "specs" / "negative" / "flexible-joint-pd-linearized-lyapunov.toml")["gas"]
    assert claim.status.label == "inconclusive"
    assert "not the linearizing law" in claim.summary


def test_local_diffeomorphism_gives_las_not_gas():
    las = _claims(ROOT / "specs" / "sine-chain-linearized-lyapunov.toml")["las"]
    assert las.status.label == "pass"
    assert las.evidence["K"] == ["1", "2"]
    assert las.evidence["P"] == [["3/2", "1/2"], ["1/2", "1/2"]]
    gas = _claims(ROOT / "tests" / "specs" / "negative" / "sine-chain-linearized-gas.toml")["gas"]
    assert gas.status.label == "inconclusive"
    assert gas.evidence["in_z"] == "GAS" and gas.evidence["in_x"] == "LAS"


def _sine_chain():
    return AffineSystem((x1, x2), sp.ImmutableMatrix([sp.sin(x2), 0]), sp.ImmutableMatrix([[0], [1]]), (0, 0))


def test_destabilizing_outer_loop_is_proven_not_as():
    # v = -(z1 - 2 z2): A_cl = [[0, 1], [-1, 2]], eigenvalues 1 (double): not asymptotically stable
    system = _sine_chain()
    u = -(x1 - 2 * sp.sin(x2)) / sp.cos(x2)
    F = sp.Matrix([sp.sin(x2), u])
    c = linearized_certificate(system, u, F, [x1])
    assert list(c.K) == [1, -2]
    assert c.in_z == "not AS" and c.in_x == "not AS"


def test_linear_state_feedback_on_the_sine_chain_is_not_the_linearizing_law():
    system = _sine_chain()
    u = -x1 - 2 * x2
    c = linearized_certificate(system, u, sp.Matrix([sp.sin(x2), u]), [x1])
    assert c.in_x is None and "not the linearizing law" in c.summary


def test_triangular_diffeomorphism():
    assert triangular_diffeomorphism([x1, x2 + x1 ** 2 + sp.sin(x1)], (x1, x2))[0] is True
    assert triangular_diffeomorphism([x2, 3 * x1 - x2 ** 3], (x1, x2))[0] is True   # any state order
    assert triangular_diffeomorphism([x1, sp.sin(x2)], (x1, x2))[0] is False         # not injective
    assert triangular_diffeomorphism([x1, x2 / (1 + x1 ** 2)], (x1, x2))[0] is False  # not proven (division)
    # a global diffeomorphism the structural test cannot prove: reported as not proven (sound, weak)
    assert triangular_diffeomorphism([x1, x2 + x2 ** 3], (x1, x2))[0] is False


def test_bad_property_is_a_spec_error(tmp_path):
    text = (ROOT / "specs" / "sine-chain-linearized-lyapunov.toml").read_text()
    spec = tmp_path / "bad.toml"
    spec.write_text(text.replace('property = "LAS"', 'property = "exponential"'))
    with pytest.raises(SpecError):
        load_spec(spec)


def test_plant_that_is_not_feedback_linearizable_is_inconclusive():
    # ball and beam (Hauser-Sastry-Kokotovic 1992): G_2 is not involutive, so there is no z at all
    B, G0 = sp.Rational(7, 10), sp.Rational(981, 100)
    f = sp.ImmutableMatrix([x2, B * (x1 * x4 ** 2 - G0 * sp.sin(x3)), x4, 0])
    system = AffineSystem((x1, x2, x3, x4), f, sp.ImmutableMatrix([[0], [0], [0], [1]]), (0, 0, 0, 0))
    u = -x1 - x2 - x3 - x4
    c = linearized_certificate(system, u, sp.Matrix(f) + sp.Matrix([0, 0, 0, u]), [x1])
    assert c.in_z is None and c.in_x is None and "not established" in c.summary


def test_dynamic_controller_is_a_spec_error(tmp_path):
    text = (ROOT / "specs" / "sine-chain-linearized-lyapunov.toml").read_text()
    text = text.replace('kind = "static"\nu = ["-(x1 + 2*sin(x2))/cos(x2)"]',
                        'kind = "dynamic"\nstates = ["r"]\nf = ["-r"]\nu = ["-(x1 + 2*sin(x2))/cos(x2)"]')
    spec = tmp_path / "dyn.toml"
    spec.write_text(text)
    with pytest.raises(SpecError, match="static controller"):
        load_spec(spec)


def test_two_link_arm_computed_torque_is_gas_in_x():
    # v = -4 q - 4 dq per joint: each block [[0, 1], [-4, -4]]; by hand A^T P + P A = -I gives
    # P = [[9/8, 1/8], [1/8, 5/32]] per joint; z = (q1, dq1, q2, dq2) = x
    claim = _claims(ROOT / "specs" / "computed-torque-two-link.toml")["gas"]
    assert claim.status.label == "pass"
    assert claim.evidence["K"] == [["4", "4", "0", "0"], ["0", "0", "4", "4"]]
    block = [["9/8", "1/8"], ["1/8", "5/32"]]
    assert claim.evidence["P"] == [block[0] + ["0", "0"], block[1] + ["0", "0"],
                                   ["0", "0"] + block[0], ["0", "0"] + block[1]]


def test_nonvanishing_denominators():
    from nlverify.theory.feedback_linearization.linearized_certificate import analytic_on_rn, nonvanishing

    assert nonvanishing(3 + sp.cos(x1)) is True
    assert nonvanishing(1 - sp.cos(x1)) is False        # zero at x1 = 0 (root c = 1 at the interval's end)
    assert nonvanishing(sp.cos(x1) + sp.cos(x2)) is False
    assert nonvanishing(sp.cos(x1)) is False
    assert analytic_on_rn(x2 / (3 + sp.cos(x1))) is True
    assert analytic_on_rn(x2 / sp.cos(x1)) is False
    assert analytic_on_rn(sp.sqrt(1 + x1 ** 2)) is False  # true, but not proven: sound, weak


def test_cli_exit_codes_and_json():
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "nlverify", "check",
                          "tests/specs/negative/flexible-joint-pd-linearized-lyapunov.toml", "--format", "json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    claim = json.loads(run.stdout)["designs"][0]["claims"][0]
    assert claim["kind"] == "linearized_lyapunov" and claim["status"] == "inconclusive"
    assert claim["evidence"]["in_x"] is None
