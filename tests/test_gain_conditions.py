"""Gain conditions (Props. 4-8): violated sufficient conditions fail; explicit bounds vs hand algebra."""

import json
import subprocess
import sys
from fractions import Fraction

import sympy as sp

from nlverify.pipeline import load_spec

PENDULUM = """
[design]
name = "pend"
[parameters]
m = 1
l = 1
g0 = 10
fv = 0
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [["m*l**2"]]
potential = "m*g0*l*(1 - cos(q))"
dissipation = [["fv"]]
[controller]
{controller}
[[claims]]
id = "gains"
kind = "gain_conditions"
"""


def _pendulum(tmp_path, controller: str):
    path = tmp_path / "pend.toml"
    path.write_text(PENDULUM.format(controller=controller))
    return path


def test_pid_kp_against_exact_kg(tmp_path, check_claim):
    # k_g = sup |m g l cos q| = 10 exactly
    ok = check_claim(_pendulum(tmp_path, 'kind = "pid"\nkp = [10.5]\nkd = [4]\nki = [1]\nq_d = [0]'))
    bad = check_claim(_pendulum(tmp_path, 'kind = "pid"\nkp = [9.5]\nkd = [4]\nki = [1]\nq_d = [0]'))
    assert ok.holds is True
    assert bad.holds is False and "may still be stable" in bad.summary


def test_ki_boundary_matches_hand_derived_routh(tmp_path, check_claim):
    # J s^3 + kd s^2 + (kp + mgl cos q_d) s + ki: Hurwitz iff kd (kp + mgl) > J ki (q_d = 0)
    f = check_claim(_pendulum(tmp_path, 'kind = "pid"\nkp = [20]\nkd = [3]\nki = [10]\nq_d = [0]'))
    ray = f.evidence["conditions"]["local stability along sigma * K_I"]
    exact = Fraction(3 * (20 + 10), 10)  # sigma* = 9
    assert Fraction(ray["sigma_stable"]) <= exact <= Fraction(ray["sigma_unstable"])
    assert Fraction(ray["sigma_unstable"]) - Fraction(ray["sigma_stable"]) < Fraction(1, 100)


def test_ki_too_large_fails(tmp_path, check_claim):
    f = check_claim(_pendulum(tmp_path, 'kind = "pid"\nkp = [20]\nkd = [3]\nki = [100]\nq_d = [0]'))
    assert f.holds is False  # sigma* = 0.9 < 1: the linearization is not Hurwitz


def test_pelican_violating_sets_fail(check_claim):
    assert check_claim("specs/pelican-pid-violating.toml", "prop5-fails").holds is False
    assert check_claim("specs/pelican-pi2d-violating.toml", "prop7-fails").holds is False
    assert check_claim("specs/pelican-pi2d.toml", "gains").holds is True


def test_pi2d_margins_use_errata_7(check_claim):
    f = check_claim("specs/pelican-pi2d-violating.toml", "prop7-fails")
    cond = f.evidence["conditions"]["B > 4 d_M I / d_m (Eq. (72))"]
    # B = 50 against 4 d_M / d_m, about 4 * 0.3614 / 0.01097 = 131.8 (not 4 d_m / d_M)
    assert cond["holds"] is False and 130 < cond["threshold_bound"] < 134


def test_computed_torque_and_observer(tmp_path, check_claim):
    ct = check_claim(_pendulum(tmp_path, 'kind = "computed_torque"\nkp = [4]\nkd = [4]\nq_d = [1]'))
    assert ct.holds is True
    assert ct.evidence["conditions"]["feedback linearization is exact"]["holds"] is True
    obs = check_claim(_pendulum(tmp_path, 'kind = "pd_observer"\nkp = [30]\nkd = [5]\nlp = [400]\nld = [40]\n'
                                       'gravity_compensation = true\nq_d = [0]'))
    assert obs.holds is True


def test_cli_violated_condition_exits_1(tmp_path):
    path = _pendulum(tmp_path, 'kind = "pid"\nkp = [5]\nkd = [4]\nki = [1]\nq_d = [0]')
    run = subprocess.run([sys.executable, "-m", "nlverify", "check", str(path), "--format", "json"],
                         capture_output=True, text=True)
    assert run.returncode == 1
    claim = json.loads(run.stdout)["designs"][0]["claims"][0]
    assert claim["status"] == "fail" and "may still be stable" in claim["summary"]
    assert claim["evidence"]["conditions"]["Kp > k_g I"]["margin"] < 0


def test_cli_controller_on_wrong_plant_is_spec_error(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text('[design]\nname = "x"\n[plant]\nkind = "lti"\nA = [[0]]\nB = [[1]]\n'
                    '[controller]\nkind = "pid"\nkp = [1]\nkd = [1]\nki = [1]\n'
                    '[[claims]]\nid = "a"\nkind = "local_exponential_stability"\n')
    run = subprocess.run([sys.executable, "-m", "nlverify", "check", str(path)], capture_output=True, text=True)
    assert run.returncode == 2
    assert "euler_lagrange" in run.stdout + run.stderr


def test_gear_ratio_scales_the_stiffness(tmp_path, check_claim):
    # actuation B = 2: the plant feels B Kp B' = 4 Kp; Kp = 3 gives 12 > k_g = 10
    path = _pendulum(tmp_path, 'kind = "pid"\nkp = [3]\nkd = [4]\nki = [1]\nq_d = [0]')
    path.write_text(path.read_text().replace('dissipation = [["fv"]]', 'dissipation = [["fv"]]\nactuation = [[2]]'))
    f = check_claim(path)
    assert f.evidence["conditions"]["Kp > k_g I"]["holds"] is True


def test_flexible_joint_shaping_threshold(tmp_path, check_claim):
    # d2V/dq2 + B Kp B' = [[mgl cos q1 + k, -k], [-k, k + kp]] > 0 for all q1 iff
    # (k - mgl)(k + kp) > k^2, i.e. kp > k mgl / (k - mgl) = 100*5/95 = 5.26
    text = open("specs/flexible-joint-dirty-derivative.toml").read()
    f = check_claim("specs/flexible-joint-dirty-derivative.toml", "prop4")
    assert f.holds is True
    name = "shaped potential strongly convex: d2V/dq2 + B Kp B' > 0 for all q"
    assert f.evidence["conditions"]["dissipation propagation (Prop. 4, 1)"]["holds"] is True
    weak = tmp_path / "weak.toml"
    weak.write_text(text.replace("kp = [10]", "kp = [5]"))
    f = check_claim(weak, "prop4")
    assert f.holds is False and f.evidence["conditions"][name]["holds"] is False
    ok = tmp_path / "ok.toml"
    ok.write_text(text.replace("kp = [10]", "kp = [5.5]"))
    assert check_claim(ok, "prop4").evidence["conditions"][name]["holds"] is True


ADAPTIVE = 'kind = "pd_adaptive"\nkp = [10]\nkd = [2]\ngamma = {gamma}\nregressor = [["g0*sin(q)"]]\ntheta = ["m*l"]\nq_d = [0]'


def test_tomei_gamma_threshold_matches_hand_algebra(tmp_path, check_claim):
    # pendulum: D = 1, C = 0 (k_c = 0), d_m = d_M = 1, Kp = 10, Kd = 2, R = 0:
    # decrease needs gamma > (2 d_M + Kd^2 / Kp) / Kd = 1.2; positivity gamma > 2 d_M / sqrt(Kp d_m) = 0.632
    name = "gamma > gamma* (Tomei's Lyapunov function, explicit)"
    above = check_claim(_pendulum(tmp_path, ADAPTIVE.format(gamma=1.25)))
    cond = above.evidence["conditions"][name]
    assert cond["holds"] is True and abs(cond["gamma_star_bound"] - 1.2) < 1e-6
    below = check_claim(_pendulum(tmp_path, ADAPTIVE.format(gamma=1.15)))
    assert below.evidence["conditions"][name]["holds"] is False and below.holds is False


def test_tomei_lyapunov_derivative_identity():
    """The identity behind adaptive_pd.gamma_star, on the Pelican arm's own closed loop (C from the model's
    Christoffel symbols): V' = -gamma q'K q' + h'' D q' + h' C(q, q')' q' - h' Kp q~ - h' K q',
    evaluated at random points to 25 digits."""
    import random

    spec = load_spec("specs/pelican-pd-adaptive.toml")
    model = spec.model
    el, control, loop = model.plant.structure, model.controller.structure, model.closed_loop
    num = model.numeric
    n = el.n
    q, dq = sp.Matrix(el.q), sp.Matrix(el.dq)
    th = sp.Matrix(control.states)
    qt = q - sp.Matrix(control.q_d).applyfunc(num)
    D, C = sp.Matrix(num(el.D)), sp.Matrix(num(el.C))
    Kp, K = sp.Matrix(num(control.gains["kp"])), sp.Matrix(num(control.gains["kd"] + el.R))
    gam = num(control.gains["gamma"][0, 0])
    h = 2 * qt / (1 + 2 * (qt.T * qt)[0])
    theta = sp.Matrix(control.theta).applyfunc(num)
    V = gam * ((dq.T * D * dq)[0] / 2 + (qt.T * Kp * qt)[0] / 2) + (h.T * D * dq)[0] \
        + ((th - theta).T * (th - theta))[0] / 2
    X = list(loop.states)
    Vdot = sum(sp.diff(V, x) * num(fx) for x, fx in zip(X, loop.f))
    hdot = h.jacobian(list(q)) * dq
    claimed = (-gam * (dq.T * K * dq) + hdot.T * D * dq + h.T * C.T * dq - h.T * Kp * qt - h.T * K * dq)[0]
    rng = random.Random(1)
    for _ in range(3):
        point = {x: sp.Rational(rng.randint(-300, 300), 100) for x in X}
        assert abs(sp.N((Vdot - claimed).xreplace(point), 30)) < 1e-20


def test_normalized_pid_linearization_against_routh(tmp_path, check_claim):
    # J s^3 + kd s^2 + (kp + m g0 l) s + eps ki (the normalization's derivative at 0 is I):
    # Hurwitz iff kd (kp + 10) > eps ki
    def les(ki):
        text = PENDULUM.format(controller=f'kind = "pid_normalized"\nkp = [20]\nkd = [3]\nki = [{ki}]\neps = 1\nq_d = [0]')
        path = tmp_path / "pn.toml"
        path.write_text(text.replace('kind = "gain_conditions"', 'kind = "local_exponential_stability"'))
        return check_claim(path)

    stable, unstable = les(80), les(100)
    assert stable.holds is True and "differentiability" in stable.evidence
    assert unstable.holds is False


_SPRINGS = """
[design]
name = "springs"
[parameters]
k1 = 30
k2 = K2
[plant]
kind = "euler_lagrange"
coordinates = ["q1", "q2"]
inertia = [[2, 0], [0, 1]]
potential = "k1*q1**2/2 + k2*(q2 - q1)**2/2"
[controller]
kind = "pid"
kp = KP
kd = [10, 6]
ki = [20, 10]
q_d = [0.1, 0.3]
[[claims]]
id = "gains"
kind = "gain_conditions"
"""


def test_kp_against_a_constant_stiffness_is_decided_exactly_at_the_boundary(tmp_path, check_claim):
    # H = [[k1 + k2, -k2], [-k2, k2]]: k2 = 20 gives eigenvalues 35 -+ 25, so k_g = 60 exactly;
    # k2 = 15 gives 30 -+ 15 sqrt(2), k_g = 51.2132034...
    cases = [("20", "[60, 60]", False), ("20", "[60.0001, 60.0001]", True), ("20", "[59.9999, 61]", False),
             ("15", "[51.2132, 60]", False), ("15", "[51.2133, 60]", True)]
    for k2, kp, expected in cases:
        path = tmp_path / "springs.toml"
        path.write_text(_SPRINGS.replace("K2", k2).replace("KP", kp))
        f = check_claim(path, "gains")
        cond = f.evidence["conditions"]["Kp > k_g I"]
        assert cond["holds"] is expected, (k2, kp, cond)
        assert cond.get("decided") == "exactly"


def test_the_exact_stiffness_path_ignores_a_sat_potential(tmp_path, check_claim):
    # V = 5 sat(q) + q^2/2: the a.e. Hessian is the constant 1, but g jumps by 5 at |q| = 1, so
    # k_g = 1 is false and "Kp = 3 > k_g" must not be decided from it
    text = """
[design]
name = "sat-potential"
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [[1]]
potential = "5*sat(q) + q**2/2"
[controller]
kind = "pid"
kp = [3]
kd = [2]
ki = [1]
q_d = [0]
[[claims]]
id = "gains"
kind = "gain_conditions"
"""
    path = tmp_path / "sat.toml"
    path.write_text(text)
    f = check_claim(path, "gains")
    assert f.holds is not True
    assert f.evidence["conditions"]["Kp > k_g I"]["holds"] is None


def test_a_non_symmetric_kp_fails_without_a_misleading_margin(tmp_path, check_claim):
    text = open("specs/pelican-pd-gravity.toml").read()
    import re

    text = re.sub(r"(?m)^kp = .*$", "kp = [[2, 3], [0, 2]]", text, count=1)
    path = tmp_path / "nonsym.toml"
    path.write_text(text)
    f = check_claim(path, next(c.id for c in load_spec(path).claims if c.kind == "gain_conditions"))
    assert f.holds is False
    cond = next(v for k, v in f.evidence["conditions"].items() if k.startswith("Kp"))
    assert cond["holds"] is False and cond["margin"] is None and "not symmetric" in cond["detail"]
