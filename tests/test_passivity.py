"""Passivity (Eqs. (35)-(38)): Proposition 1 for EL plants, KYP for LTI plants — known answers."""

import sympy as sp

from nlverify.model.euler_lagrange import el_plant
from nlverify.symbols.names import symbol
from nlverify.pipeline import load_spec
from nlverify.exact.ldl import positive_semidefinite
from nlverify.certify.kyp import lti_passivity
from nlverify.theory.passivity.storage import el_passivity, nonnegative


def exact_psd(M):
    return positive_semidefinite(M).holds

R = sp.Rational
q1, q2, dq1, dq2 = (symbol(n) for n in ("q1", "q2", "dq1", "dq2"))
ARM_D = sp.Matrix([[2 + sp.cos(q2), R(1, 3) + sp.cos(q2) / 2], [R(1, 3) + sp.cos(q2) / 2, R(1, 3)]])


def ident(e):
    return e


def _arm(Rd=None, F=None):
    return el_plant((q1, q2), (dq1, dq2), (symbol("u1"), symbol("u2")), ARM_D, 3 * (1 - sp.cos(q1)),
                    R=Rd, F=F).structure


def test_exact_psd_known_matrices():
    assert exact_psd(sp.Matrix([[1, 1], [1, 1]])) is True          # singular PSD
    assert exact_psd(sp.Matrix([[1, 2], [2, 1]])) is False         # indefinite
    assert exact_psd(sp.Matrix([[0, 1], [1, 0]])) is False         # zero pivot with a nonzero row
    assert exact_psd(sp.Matrix([[0, 0], [0, 3]])) is True


def test_nonnegative_friction_terms():
    x = symbol("x")
    assert nonnegative(3 * x**2 + 2 * x * sp.sign(x)) is True     # viscous + Coulomb
    assert nonnegative(-x**2) is None                              # never claims False


def test_undamped_arm_is_passive_not_osp():
    el = _arm()
    assert el_passivity(el, ident, "passive").holds is True
    assert el_passivity(el, ident, "osp").holds is False
    assert el_passivity(el, ident, "isp", R(1, 10)).holds is False


def test_damped_arm_osp_delta_is_min_eigenvalue_of_R():
    el = _arm(sp.diag(R(1, 2), R(3, 2)))
    res = el_passivity(el, ident, "osp")
    assert res.holds is True and sp.Rational(res.evidence["delta"]) == R(1, 2)
    assert el_passivity(el, ident, "osp", R(6, 10)).holds is False


def test_energy_generating_damping_is_not_passive():
    el = _arm(sp.diag(R(-1, 10), 1))
    assert el_passivity(el, ident, "passive").holds is False


def test_coulomb_friction_keeps_passivity():
    el = _arm(F=sp.Matrix([R(1, 5) * sp.sign(dq1), R(1, 10) * dq2]))
    assert el_passivity(el, ident, "passive").holds is True


def test_rlc_kyp_known_answer(tmp_path):
    # Series RLC: H = q^2/(2C) + L i^2/2, dH/dt = v i - R i^2: OSP with delta = R, not more.
    spec = load_spec("specs/rlc-series-lti.toml")
    assert lti_passivity(spec.model, "passive", None).holds is True
    assert lti_passivity(spec.model, "osp", R(2)).holds is True
    assert lti_passivity(spec.model, "osp", R(21, 10)).holds is False


def test_non_passive_lti_is_refuted(tmp_path):
    # y = charge (position) instead of current: B'P = C forces P12 = L, then the KYP (1,1) term is
    # -1/C*... positive: a position output is not passive.
    text = open("specs/rlc-series-lti.toml").read().replace("C = [[0, 1]]", "C = [[1, 0]]")
    text = text[:text.index("[[claims]]")] + '[[claims]]\nid = "p"\nkind = "passive"\n'
    path = tmp_path / "pos.toml"
    path.write_text(text)
    res = lti_passivity(load_spec(path).model, "passive", None)
    assert res.holds is not True
