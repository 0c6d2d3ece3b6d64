"""energy_lyapunov: energy certificates of EL loops against hand-derived V', and loops that must not pass."""

import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from nlverify.errors import SpecError
from nlverify.pipeline import load_spec
from nlverify.interval.boxes import Region
from nlverify.theory.energy import templates as E
from nlverify.theory.energy.derivative import forces, time_derivative

ROOT = Path(__file__).resolve().parents[1]

PENDULUM = """
[design]
name = "pend"
[parameters]
m = 2
l = 1
g0 = 10
fv = {fv}
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [["m*l**2"]]
potential = "m*g0*l*(1 - cos(q))"
dissipation = [["fv"]]
[controller]
{controller}
[[claims]]
id = "energy"
kind = "energy_lyapunov"
{options}
"""


def _spec(tmp_path, controller, options="", fv="0.5"):
    path = tmp_path / "pend.toml"
    path.write_text(PENDULUM.format(controller=controller, options=options, fv=fv))
    return load_spec(path)


def _symbols(spec, *names):
    table = {s.name: s for s in spec.model.closed_loop.states}
    return [table[n] for n in names]


def test_pendulum_pd_gravity_vdot_by_hand(tmp_path, check_claim):
    # V = 1/2 m l^2 w^2 + 1/2 kp (q - q_d)^2 and u = -kp q~ - kd w + m g l sin q:
    # m l^2 w' = u - m g l sin q - fv w, so V' = w(-kp q~ - kd w - fv w) + kp q~ w = -(kd + fv) w^2
    spec = _spec(tmp_path, 'kind = "pd_gravity"\nkp = [5]\nkd = [3]\nq_d = [0.5]')
    q, w = _symbols(spec, "q", "dq")
    template = E.energy_template(spec.model)
    tau, _ = forces(spec.model)
    vdot, _ = time_derivative(spec.model, template, tau)
    assert sp.expand(vdot - (-(3 + sp.Rational(1, 2)) * w**2)) == 0
    assert sp.expand(spec.model.numeric(template.V) - (w**2 + sp.Rational(5, 2) * (q - sp.Rational(1, 2))**2)) == 0
    f = check_claim(spec)
    assert f.holds is True and "GAS" in f.summary
    assert f.evidence["V_dot"] == "-dq**2*(3 + fv)"


def test_positive_velocity_feedback_is_not_a_certificate(tmp_path, check_claim):
    # kd = -1 with fv = 1/2: V' = +(1/2) w^2 >= 0: the energy is no certificate (and the loop is unstable)
    f = check_claim(_spec(tmp_path, 'kind = "pd_gravity"\nkp = [5]\nkd = [-1]\nq_d = [0]'))
    assert f.holds is not True
    assert "dissipation" in f.reason


def test_negative_stiffness_is_not_a_certificate(tmp_path, check_claim):
    f = check_claim(_spec(tmp_path, 'kind = "pd_gravity"\nkp = [-1]\nkd = [3]\nq_d = [0]'))
    assert f.holds is not True
    assert "strongly convex" in f.reason


def test_dirty_derivative_without_enough_stiffness_is_not_gas(tmp_path, check_claim):
    # shaped potential m g l (1 - cos q) + kp q^2/2 - q u*: Hessian 20 cos q + kp < 0 at q = pi for kp = 5
    ctrl = 'kind = "dirty_derivative"\nkp = [5]\nkd = [2]\na = [10]\nb = [10]\nq_d = [0]'
    f = check_claim(_spec(tmp_path, ctrl))
    assert f.holds is not True
    ok = check_claim(_spec(tmp_path, ctrl.replace("kp = [5]", "kp = [25]")))
    assert ok.holds is True


def test_pid_vdot_by_hand(tmp_path, check_claim):
    # Kelly's function for the pendulum: J = m l^2 = 2, mgl = 20, z = v - mgl sin q_d.
    # -V' = (kd + fv - eps J) w^2 + eps q~ (mgl sin q - mgl sin q_d) + (eps kp - ki) q~^2 + eps (kd + fv) q~ w
    spec = _spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [4]\nki = [10]\nq_d = [0]', 'region = { ball = 0.5 }')
    q, w, v = _symbols(spec, "q", "dq", "v1")
    template = E.strict_template(spec.model)
    tau, _ = forces(spec.model)
    vdot, _ = time_derivative(spec.model, template, tau)
    eps, half = E.EPS, sp.Rational(1, 2)
    hand = ((4 + half - 2 * eps) * w**2 + eps * q * 20 * sp.sin(q) + (30 * eps - 10) * q**2
            + eps * (4 + half) * q * w)
    assert sp.expand(-vdot - hand) == 0
    assert not vdot.has(v)
    f = check_claim(spec)
    assert f.holds is True, f.reason
    assert "region" in f.evidence and f.evidence["level"] > 0


def test_pid_gas_never_passes(tmp_path, check_claim):
    spec = _spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [4]\nki = [10]\nq_d = [0]', 'property = "GAS"')
    f = check_claim(spec)
    assert f.holds is None and "semiglobal" in f.summary


def test_pid_with_too_large_ki_is_inconclusive(tmp_path, check_claim):
    # kd (kp + mgl) < J ki: the linearization is unstable, so no certificate may pass
    spec = _spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [1]\nki = [100]\nq_d = [0]', 'region = { ball = 0.1 }')
    assert check_claim(spec).holds is not True


def test_fixed_epsilon_outside_the_admissible_range_fails_to_prove(tmp_path, check_claim):
    # eps kp > ki is needed for -V' > 0 along q~: eps = 1/10 < ki/kp = 1/3
    spec = _spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [4]\nki = [10]\nq_d = [0]',
                 'epsilon = 0.1\nregion = { box = [0.3, 0.3] }')
    f = check_claim(spec)
    assert f.holds is None and f.evidence["tried"][0]["epsilon"] == "1/10"


def test_option_errors(tmp_path):
    with pytest.raises(SpecError, match="epsilon"):
        _spec(tmp_path, 'kind = "pd_gravity"\nkp = [5]\nkd = [3]', "epsilon = 0.5")
    with pytest.raises(SpecError, match="exactly one"):
        _spec(tmp_path, 'kind = "pid"\nkp = [5]\nkd = [3]\nki = [1]', "region = { ball = 1, box = [1, 1] }")
    with pytest.raises(SpecError):
        _spec(tmp_path, 'kind = "pid"\nkp = [5]\nkd = [3]\nki = [1]', "region = { box = [1] }")


def test_region_geometry():
    ball = Region("ball", (1.0,))
    assert ball.outside(((0.8, 0.9), (0.8, 0.9)))
    assert not ball.outside(((0.6, 0.9), (0.0, 0.1)))
    assert ball.inside(((0.0, 0.5), (0.0, 0.5)))
    box = Region("box", (1.0, 2.0))
    assert box.inside(((-1.0, 1.0), (-2.0, 2.0))) and box.outside(((1.1, 1.2), (0, 1)))


def test_shipped_specs_with_energy_claims_pass():
    specs = ["specs/pelican-pd-gravity.toml", "specs/pendulum-pid.toml"]
    out = subprocess.run([sys.executable, "-m", "nlverify", "check", *specs], cwd=ROOT, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "energy_lyapunov" in out.stdout


def test_saturated_pid_only_in_the_linear_zone(tmp_path, check_claim):
    ctrl = 'kind = "pid_saturated"\nkp = [30]\nkd = [4]\nki = [10]\nq_d = [0]'
    inside = check_claim(_spec(tmp_path, ctrl, "region = { ball = 0.5 }"))
    assert inside.holds is True and "sat(y~) = y~" in inside.evidence["linear_zone"]
    outside = check_claim(_spec(tmp_path, ctrl, "region = { ball = 1.5 }"))
    assert outside.holds is None and "linear zone" in outside.reason
    gas = check_claim(_spec(tmp_path, ctrl, 'property = "GAS"'))
    assert gas.holds is None


@pytest.mark.parametrize("radius", [0.5, 3.5])
def test_level_is_below_the_sampled_minimum_of_w_on_the_boundary(tmp_path, radius, check_claim):
    # soundness of the sublevel step: c <= min of W = min_z V over the sphere, sampled independently.
    # radius 3.5 exercises the fallbacks: -V' is not convex on the whole ball (value cover), and the
    # level comes from branch and bound on the sphere
    import numpy as np

    spec = _spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [4]\nki = [10]\nq_d = [0]', f'region = {{ ball = {radius} }}')
    f = check_claim(spec)
    assert f.holds is True
    if radius > 3:
        assert "-V' > 0 on the region" in f.evidence["steps"]
    eps = sp.Rational(f.evidence["epsilon"])
    q, w = _symbols(spec, "q", "dq")
    J, mgl, kp, ki = 2, 20, 30, 10
    # W by hand: 1/2 J w^2 + mgl (1 - cos q) + 1/2 kp q^2 + eps q J w - ki q^2 / (2 eps)
    W = sp.lambdify((q, w), J * w**2 / 2 + mgl * (1 - sp.cos(q)) + kp * q**2 / 2 + eps * q * J * w
                    - ki * q**2 / (2 * eps))
    angles = np.linspace(0, 2 * np.pi, 2000)
    sampled = min(W(radius * np.cos(a), radius * np.sin(a)) for a in angles)
    assert 0 < f.evidence["level"] <= sampled


def test_singular_integral_gain_is_inconclusive_not_an_error(tmp_path, check_claim):
    f = check_claim(_spec(tmp_path, 'kind = "pid"\nkp = [30]\nkd = [4]\nki = [0]\nq_d = [0]', 'region = { ball = 0.5 }'))
    assert f.holds is None and "singular" in f.reason


def test_no_template_kinds_are_inconclusive(tmp_path, check_claim):
    # pd_observer, pi2d (tests/test_energy_output_feedback.py) and pid_normalized
    # (tests/test_normalized_pid.py) have regional certificates now; computed torque has none
    ctrl = 'kind = "computed_torque"\nkp = [30]\nkd = [4]\nq_d = [0]'
    f = check_claim(_spec(tmp_path, ctrl))
    assert f.holds is None and "no energy template" in f.summary


def test_dirty_derivative_vdot_by_hand(tmp_path, check_claim):
    # theta = qc + b q, qc' = -a theta, u = -kp q~ - kd theta + m g l sin q_d. With
    # V = 1/2 J w^2 + U(q) + kd theta^2 / (2 b): V' = -fv w^2 - (kd a / b) theta^2 (Prop. 4's F_c)
    spec = _spec(tmp_path, 'kind = "dirty_derivative"\nkp = [25]\nkd = [2]\na = [10]\nb = [4]\nq_d = [0.5]')
    w, qc, q = _symbols(spec, "dq", "qc1", "q")
    template = E.energy_template(spec.model)
    tau, _ = forces(spec.model)
    vdot, _ = time_derivative(spec.model, template, tau)
    theta = qc + 4 * q
    assert sp.expand(vdot - (-sp.Rational(1, 2) * w**2 - sp.Rational(2 * 10, 4) * theta**2)) == 0
    assert check_claim(spec).holds is True


def test_two_link_pd_gravity_vdot_by_hand(check_claim):
    # the Pelican arm has R = 0, so V' = -dq' Kd dq = -7 dq1^2 - 3 dq2^2 (the Coriolis terms cancel by P1)
    spec = load_spec(ROOT / "specs" / "pelican-pd-gravity.toml")
    claim = next(c for c in spec.claims if c.kind == "energy_lyapunov")
    f = check_claim(spec, claim.id)
    dq1, dq2 = _symbols(spec, "dq1", "dq2")
    template = E.energy_template(spec.model)
    tau, _ = forces(spec.model)
    vdot, _ = time_derivative(spec.model, template, tau)
    assert sp.simplify(vdot - (-7 * dq1**2 - 3 * dq2**2)) == 0
    assert f.holds is True


@pytest.mark.parametrize("friction, passes", [('"dq/10 + tanh(5*dq)/5"', True), ('"dq**3"', True),
                                              ('"sign(dq)/5"', False), ('"-dq/10"', False)])
def test_friction_in_the_energy_balance(tmp_path, friction, passes, check_claim):
    # V' = -(kd + fv) w^2 - w F(w): a decrease only when w F(w) >= 0 is proven (continuous laws)
    path = tmp_path / "pend.toml"
    text = PENDULUM.format(controller='kind = "pd_gravity"\nkp = [5]\nkd = [3]\nq_d = [0]', options="", fv="0.5")
    path.write_text(text.replace('dissipation = [["fv"]]', f'dissipation = [["fv"]]\nfriction = [{friction}]'))
    spec = load_spec(path)
    w, = _symbols(spec, "dq")
    f = check_claim(spec)
    assert (f.holds is True) is passes
    if passes:
        template = E.energy_template(spec.model)
        F = spec.model.plant.structure.F[0]
        assert sp.expand(spec.model.numeric(template.target) - (-(3 + sp.Rational(1, 2)) * w**2 - w * F)) == 0
