"""Tracking q_d(t) with computed torque (Eq. (34)): the law, time-varying loops, refusals, tracking_error.

Independent truth: the law and the error dynamics are derived by hand below (q'' = v after the
cancellation, e = q - q_d, so e'' = v - q_d''), and the rates come from the textbook roots of
s^2 + kd s + kp.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from nlverify.claims.autonomy import refuse_time_varying
from nlverify.claims.registry import lookup
from nlverify.errors import SpecError
from nlverify.symbols.names import TIME, symbol
from nlverify.model.system import ClosedLoop
from nlverify.pipeline import check_claim
from nlverify.results import Status
from nlverify.pipeline import load_spec
from nlverify.theory.tracking.error_dynamics import decay_rate, error_dynamics, error_symbols

ROOT = Path(__file__).resolve().parents[1]

PENDULUM = """
[design]
name = "p"
[parameters]
m = 2
l = 0.5
g0 = 9.81
b = 0.3
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [["{inertia}"]]
potential = "m*g0*l*(1 - cos(q))"
dissipation = [["b"]]
[controller]
kind = "{kind}"
kp = {kp}
kd = {kd}
{extra}
q_d = [{q_d}]
{claims}
"""


def _spec(tmp_path, claims, kind="computed_torque", kp="[16]", kd="[8]", q_d='"sin(t)"', extra="",
          inertia="m*l**2"):
    path = tmp_path / "p.toml"
    path.write_text(PENDULUM.format(claims=claims, kind=kind, kp=kp, kd=kd, q_d=q_d, extra=extra, inertia=inertia))
    return path


def _claim(kind, **opts):
    lines = ['[[claims]]', 'id = "c"', f'kind = "{kind}"']
    lines += [f"{k} = {json.dumps(v) if isinstance(v, str) else v}" for k, v in opts.items()]
    return "\n".join(lines)


def _result(path, index=0):
    spec = load_spec(path)
    return check_claim(spec, spec.claims[index])


# -- the law (hand-derived) -----------------------------------------------------------------------
def test_computed_torque_law_tracks_with_plus_qd_ddot(tmp_path):
    spec = load_spec(_spec(tmp_path, _claim("el_structure")))
    q, dq = symbol("q"), symbol("dq")
    m, l, g0, b = (sp.Rational(2), sp.Rational(1, 2), sp.Rational(981, 100), sp.Rational(3, 10))
    t = TIME
    qd = sp.sin(t)
    # u = D (q_d'' - kp (q - q_d) - kd (q' - q_d')) + g + R q'   (by hand, for D = m l^2)
    by_hand = m * l**2 * (sp.diff(qd, t, 2) - 16 * (q - qd) - 8 * (dq - sp.diff(qd, t))) \
        + m * g0 * l * sp.sin(q) + b * dq
    u = spec.model.numeric(spec.model.controller.u[0])
    assert sp.simplify(u - by_hand) == 0
    loop = spec.model.closed_loop
    assert loop.time_varying
    assert [sp.simplify(a - b) for a, b in zip(loop.equilibrium, (qd, sp.cos(t)))] == [0, 0]


def test_constant_set_point_loop_stays_autonomous(tmp_path):
    spec = load_spec(_spec(tmp_path, _claim("local_exponential_stability"), q_d="0.5"))
    assert not spec.model.closed_loop.time_varying
    assert refuse_time_varying(spec.model, "x") is None
    assert check_claim(spec, spec.claims[0]).status is Status.PASS


# -- tracking_error ---------------------------------------------------------------------------------
def test_tracking_error_proves_the_textbook_error_dynamics(tmp_path):
    result = _result(_spec(tmp_path, _claim("tracking_error")))
    assert result.status is Status.PASS, result.summary
    # e'' + 8 e' + 16 e = 0: A = [[0, 1], [-16, -8]], double root -4
    assert result.evidence["A"] == [["0", "1"], ["-16", "-8"]]
    assert result.evidence["matches_eq34"] is True
    assert result.evidence["spectral_abscissa"] == "-4"
    assert sp.Rational(result.evidence["decay_rate"]) < 4


@pytest.mark.parametrize("rate, status", [(3.9, Status.PASS), (4, Status.INCONCLUSIVE), (5, Status.FAIL)])
def test_claimed_rate_is_strict(tmp_path, rate, status):
    # s^2 + 20 s + 64 = (s + 4)(s + 16): every rate below 4 holds, and 4 itself too (the roots are
    # distinct, so |E(t)| <= M exp(-4 t) |E(0)|): "fail" at 4 let expect = false pass a false claim.
    # At the abscissa the claim is left undecided (red team 2); above it, it fails.
    result = _result(_spec(tmp_path, _claim("tracking_error", rate=rate), kp="[64]", kd="[20]"))
    assert result.status is status, result.summary


def test_negative_kd_fails_exactly(tmp_path):
    result = _result(_spec(tmp_path, _claim("tracking_error"), kd="[-1]"))
    assert result.status is Status.FAIL
    assert "not Hurwitz" in result.summary


def test_regulation_is_tracking_of_a_constant(tmp_path):
    result = _result(_spec(tmp_path, _claim("tracking_error"), q_d="0.5"))
    assert result.status is Status.PASS
    assert "the set-point" in result.summary


def test_indefinite_inertia_is_not_a_pass(tmp_path):
    result = _result(_spec(tmp_path, _claim("tracking_error"), inertia="cos(q)"))
    assert result.status is not Status.PASS


def _wrong_sign_loop(sign):
    """A pendulum (D = 1, g = sin q) under u = v + sin q with v = sign*q_d'' - kp e - kd e'."""
    q, dq = symbol("q"), symbol("dq")
    t = TIME
    qd = sp.sin(t)
    v = sign * sp.diff(qd, t, 2) - 4 * (q - qd) - 4 * (dq - sp.diff(qd, t))
    f = sp.ImmutableMatrix([dq, v])  # q'' = -sin q + u = v
    return ClosedLoop((q, dq), f, sp.ImmutableMatrix([v + sp.sin(q)]), (qd, sp.diff(qd, t)))


def test_the_seeds_minus_sign_leaves_a_residual():
    """Eq. (34)'s text prints v = ... - q_d'': then e'' + kd e' + kp e = -2 q_d'' = 2 sin t."""
    loop = _wrong_sign_loop(-1)
    errors = error_symbols(loop, set())
    dyn = error_dynamics(loop, lambda e: e, errors)
    assert dyn.A is None and dyn.disproved
    assert sp.simplify(dyn.residual[1] - 2 * sp.sin(TIME)) == 0
    good = error_dynamics(_wrong_sign_loop(1), lambda e: e, errors)
    assert good.A == sp.Matrix([[0, 1], [-4, -4]])


def test_decay_rate_against_known_roots():
    # distinct roots -2, -3: rate < 2; a complex pair -1 +- 2i: rate < 1
    rate, abscissa, _ = decay_rate(sp.Matrix([[0, 1], [-6, -5]]))
    assert abscissa == -2 and 0 < rate < 2
    rate, abscissa, _ = decay_rate(sp.Matrix([[0, 1], [-5, -2]]))
    assert abscissa == -1 and 0 < rate < 1
    assert decay_rate(sp.Matrix([[0, 1], [-1, 1]]))[0] is None


# -- refusals of the autonomous engines ------------------------------------------------------------
@pytest.mark.parametrize("claim", [
    _claim("local_exponential_stability"),
    _claim("gain_conditions"),
    _claim("lyapunov", property="GAS"),
    _claim("energy_lyapunov", property="GAS"),
    _claim("hurwitz", matrix="closed_loop"),
])
def test_autonomous_engines_refuse_a_tracking_loop(tmp_path, claim):
    result = _result(_spec(tmp_path, claim))
    assert result.status is Status.INCONCLUSIVE, result.summary
    assert "time-varying" in result.summary and "tracking_error" in result.summary


def test_plant_claims_still_apply(tmp_path):
    # the plant itself is autonomous: its structure and passivity are unaffected by q_d(t)
    assert _result(_spec(tmp_path, _claim("el_structure"))).status is Status.PASS
    assert _result(_spec(tmp_path, _claim("passive", property="passive"))).status is Status.PASS


def test_helper_refuses_any_time_varying_loop():
    class _Model:
        closed_loop = _wrong_sign_loop(1)

    finding = refuse_time_varying(_Model(), "a Lyapunov function of the linearization")
    assert finding.holds is None and "time-varying" in finding.summary


# -- spec errors -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kind, extra", [("pd_gravity", ""), ("pid", "ki = [1]"), ("pd_observer", "lp = [1]\nld = [1]")])
def test_regulating_kinds_refuse_q_d_of_t(tmp_path, kind, extra):
    with pytest.raises(SpecError) as err:
        load_spec(_spec(tmp_path, _claim("el_structure"), kind=kind, extra=extra))
    text = str(err.value)
    assert err.value.key == "controller.q_d[0]" and "computed_torque" in text and kind in text


def test_unknown_name_in_q_d_is_located(tmp_path):
    with pytest.raises(SpecError) as err:
        load_spec(_spec(tmp_path, _claim("el_structure"), q_d='"sin(tau)"'))
    assert err.value.key.startswith("controller.q_d") and "tau" in str(err.value)


def test_simulation_certificate_is_refused_on_a_tracking_loop(tmp_path):
    claim = ('[[claims]]\nid = "a"\nkind = "simulation"\nexpect = "tracks"\nt_final = 1.0\n'
             'initial = [[0, 1]]\noutput = ["q"]\nreference = ["sin(t)"]\ncertificate = { V = "q**2 + dq**2" }\n')
    with pytest.raises(SpecError, match="time-varying") as err:
        load_spec(_spec(tmp_path, claim))
    assert err.value.key == "claims[0].certificate"


# -- simulation on the time-varying loop -------------------------------------------------------------
def test_simulation_tracks_and_converges_to_the_desired_trajectory(tmp_path):
    tracks = ('[[claims]]\nid = "a"\nkind = "simulation"\nexpect = "tracks"\nt_final = 6.0\n'
              'initial = [[0.5, 0.0], [-0.4, 2.0]]\noutput = ["q"]\nreference = ["sin(t)"]\n'
              '[[claims]]\nid = "b"\nkind = "simulation"\nexpect = "converges"\nt_final = 6.0\n'
              'initial = [[0.5, 0.0]]\ntolerance = 0.01\n')
    spec = load_spec(_spec(tmp_path, tracks))
    a, b = (check_claim(spec, c) for c in spec.claims)
    assert a.status is Status.PASS, a.summary
    assert b.status is Status.PASS and "x_d(t)" in b.evidence["criterion"], b.summary


# -- shipped and negative specs through the CLI ------------------------------------------------------
def _cli(path, *extra):
    out = subprocess.run([sys.executable, "-m", "nlverify", "check", path, "--format", "json", *extra],
                         cwd=ROOT, capture_output=True, text=True)
    return out.returncode, {c["id"]: c["status"] for c in json.loads(out.stdout)["designs"][0]["claims"]}


def test_shipped_tracking_spec_passes_and_renders(tmp_path):
    code, statuses = _cli("specs/two-link-computed-torque-tracking.toml", "--report", str(tmp_path))
    assert code == 0 and set(statuses.values()) == {"pass"}, statuses
    name = "two-link-computed-torque-tracking"
    markdown = (tmp_path / f"{name}.md").read_text()
    assert "{q_{1}}_{d}" in markdown and "tracking_error" in markdown
    html = (tmp_path / f"{name}.html").read_text()
    assert "desired trajectory" in html
    states = (tmp_path / name / "sim-tracks-states.svg").read_text()
    assert "reference" in states  # the outputs are plotted against y_d(t)


def test_negative_tracking_spec_never_passes():
    code, statuses = _cli("tests/specs/negative/two-link-computed-torque-negative-kd.toml")
    assert code == 1 and statuses == {"tracking": "fail", "sim-tracks": "fail"}


def test_report_names_the_desired_trajectory(tmp_path):
    from nlverify.report.document import describe_model

    spec = load_spec(_spec(tmp_path, _claim("el_structure")))
    texts = [eq.text for block in describe_model(spec.model).blocks for eq in block.equations]
    assert any(t.startswith("desired trajectory: q = sin(t)") for t in texts), texts


@pytest.mark.parametrize("q_d, culprit", [('"abs(sin(t))"', "Abs"), ('"sqrt(t)"', "sqrt"), ('"1/(1 + t)"', "1/"),
                                          ('"tan(t)"', "tan"), ('"sat(t)"', "sat"), ('"log(1 + t**2)"', "log")])
def test_reference_must_be_smooth(tmp_path, q_d, culprit):
    with pytest.raises(SpecError) as err:
        load_spec(_spec(tmp_path, _claim("el_structure"), q_d=q_d))
    assert err.value.key == "controller.q_d[0]" and "smooth" in str(err.value)


def test_smooth_references_are_accepted(tmp_path):
    spec = load_spec(_spec(tmp_path, _claim("el_structure"), q_d='"t**2*exp(-t) + atan(sin(3*t))"'))
    assert spec.model.closed_loop.time_varying


COUPLED = """
[design]
name = "coupled"
[parameters]
fc = 0.2
[plant]
kind = "euler_lagrange"
coordinates = ["q1", "q2"]
inertia = [["3 + cos(q2)", "1 + cos(q2)/2"], ["1 + cos(q2)/2", "1"]]
potential = "20*(1 - cos(q1)) + 10*(1 - cos(q1 + q2))"
dissipation = [["0.3", "0.1"], ["0.1", "0.2"]]
friction = ["fc*sign(dq1)", "fc*tanh(10*dq2)"]
[controller]
kind = "computed_torque"
kp = [[50, 5], [5, 40]]
kd = [[10, 1], [1, 12]]
q_d = ["sin(2*t)", "t**2*exp(-t)"]
[[claims]]
id = "c"
kind = "tracking_error"
"""


def test_full_gain_matrices_friction_and_exponential_reference(tmp_path):
    """Friction and dissipation are cancelled exactly; exp(-t) and its inverse exp(t) cancel too.

    A = [[0, I], [-Kp, -Kd]]; det(s^2 I + Kd s + Kp) = s^4 + 22 s^3 + 209 s^2 + 990 s + 1975 (by hand).
    """
    path = tmp_path / "c.toml"
    path.write_text(COUPLED)
    result = _result(path)
    assert result.status is Status.PASS, result.summary
    assert result.evidence["A"] == [["0", "0", "1", "0"], ["0", "0", "0", "1"],
                                    ["-50", "-5", "-10", "-1"], ["-5", "-40", "-1", "-12"]]
    s = sp.Symbol("s")
    poly = sp.Matrix([[s**2 + 10 * s + 50, s + 5], [s + 5, s**2 + 12 * s + 40]]).det()
    assert sp.expand(poly - (s**4 + 22 * s**3 + 209 * s**2 + 990 * s + 1975)) == 0
    # numpy's eigenvalues (about -4.948 +- 4.90j, -6.05 +- 2.02j) put the abscissa near -4.948
    assert 4.8 < float(sp.Rational(result.evidence["decay_rate"])) < 4.948


def test_a_plant_term_undefined_somewhere_blocks_the_global_conclusion(tmp_path):
    # V = m g0 l (1 - cos q) + 1/(1 + q) is singular at q = -1: the cancellation "proves" the
    # identity, but the loop is undefined there, so no global tracking may be concluded
    path = _spec(tmp_path, _claim("tracking_error"))
    text = path.read_text().replace('potential = "m*g0*l*(1 - cos(q))"', 'potential = "m*g0*l*(1 - cos(q)) + 1/(1 + q)"')
    path.write_text(text)
    result = _result(path)
    assert result.status is Status.INCONCLUSIVE and "plant.potential" in result.summary


def test_bounded_friction_is_cancelled(tmp_path):
    path = _spec(tmp_path, _claim("tracking_error"))
    path.write_text(path.read_text().replace('dissipation = [["b"]]', 'dissipation = [["b"]]\nfriction = ["0.2*sign(dq) + 0.1*sat(5*dq) + abs(dq)*dq"]'))
    assert _result(path).status is Status.PASS


def test_irrational_gains(tmp_path):
    # kp = pi^2, kd = 2 pi: (s + pi)^2, abscissa -pi (exact), rate just inside it
    result = _result(_spec(tmp_path, _claim("tracking_error"), kp='["pi**2"]', kd='["2*pi"]'))
    assert result.status is Status.PASS, result.summary
    assert result.evidence["spectral_abscissa"] == "-pi"
    assert 3.1 < float(sp.Rational(result.evidence["decay_rate"])) < float(sp.pi)


def test_expect_false_asserts_no_exponential_tracking(tmp_path):
    claim = _claim("tracking_error") + "\nexpect = false"
    assert _result(_spec(tmp_path, claim, kd="[-1]")).status is Status.PASS
    assert _result(_spec(tmp_path, claim)).status is Status.FAIL
