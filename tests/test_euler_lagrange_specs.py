"""EL specs end to end: reading, located spec errors, structure claims that must not pass."""

import pytest
import sympy as sp

from nlverify.claims.registry import lookup
from nlverify.errors import SpecError
from nlverify.pipeline import load_spec

BASE = """
[design]
name = "x"
[parameters]
a = 2
[plant]
kind = "euler_lagrange"
coordinates = ["q1", "q2"]
{plant}
{controller}
[[claims]]
id = "c"
kind = "{claim}"
"""
ARM = 'inertia = [["a + cos(q2)", "0.5*cos(q2)"], ["0.5*cos(q2)", "1"]]\npotential = "3*(1 - cos(q1))"'


def _write(tmp_path, plant=ARM, controller="", claim="el_structure"):
    path = tmp_path / "s.toml"
    path.write_text(BASE.format(plant=plant, controller=controller, claim=claim))
    return path


def _check(path):
    spec = load_spec(path)
    return lookup(spec.claims[0].kind).check(spec.model, spec.claims[0])


def test_reads_plant_and_default_velocity_names(tmp_path):
    spec = load_spec(_write(tmp_path))
    assert [s.name for s in spec.model.plant.states] == ["q1", "q2", "dq1", "dq2"]
    assert [s.name for s in spec.model.plant.inputs] == ["u1", "u2"]
    assert _check(_write(tmp_path)).holds is True


@pytest.mark.parametrize("plant, key, words", [
    ('inertia = [["1", "0"]]\npotential = "0"', "plant.inertia", "rows"),
    (ARM + '\nactuation = [[1, 0, 0], [0, 1, 0]]', "plant.actuation", "at most"),
    (ARM + '\ninertai = 3', "plant.inertai", "inertia"),
    (ARM + '\nranges = { q3 = [0, 1] }', "plant.ranges.q3", "not a coordinate"),
    ('inertia = [["1", "0"], ["0", "__import__"]]', "plant.inertia", ""),
])
def test_spec_errors_are_located(tmp_path, plant, key, words):
    with pytest.raises(SpecError) as err:
        load_spec(_write(tmp_path, plant))
    assert err.value.key.startswith(key) and words in str(err.value)


def test_controller_errors(tmp_path):
    under = 'inertia = [["1", "0"], ["0", "1"]]\npotential = "0"\nactuation = [[0], [1]]'
    with pytest.raises(SpecError, match="fully actuated"):
        load_spec(_write(tmp_path, under, '[controller]\nkind = "pd_gravity"\nkp = [1]\nkd = [1]'))
    with pytest.raises(SpecError, match="expected 2"):
        load_spec(_write(tmp_path, ARM, '[controller]\nkind = "pid"\nkp = [1, 2, 3]\nkd = [1, 1]\nki = [1, 1]'))
    with pytest.raises(SpecError, match="missing required gain 'ki'"):
        load_spec(_write(tmp_path, ARM, '[controller]\nkind = "pid"\nkp = [1, 2]\nkd = [1, 1]'))
    with pytest.raises(SpecError, match="tracking"):
        load_spec(_write(tmp_path, ARM, '[controller]\nkind = "pd_gravity"\nkp = [1, 1]\nkd = [1, 1]\n'
                                        'q_d = ["sin(t)", "0"]'))


def test_set_point_moves_the_equilibrium(tmp_path):
    spec = load_spec(_write(tmp_path, ARM, '[controller]\nkind = "pid"\nkp = [9, 9]\nkd = [1, 1]\nki = [1, 1]\n'
                                           'q_d = [0.5, 0]'))
    eq = spec.model.closed_loop.equilibrium
    assert eq[:4] == (sp.Rational(1, 2), 0, 0, 0)
    assert sp.simplify(eq[4] - 3 * sp.sin(sp.Rational(1, 2))) == 0  # v* = g1(q_d)


def test_indefinite_inertia_fails_structure(tmp_path):
    bad = 'inertia = [["cos(q2)", "0"], ["0", "1"]]\npotential = "0"'
    f = _check(_write(tmp_path, bad))
    assert f.holds is False and "positive_definite" in f.summary


def test_nonsymmetric_inertia_fails_structure(tmp_path):
    bad = 'inertia = [["2", "cos(q1)"], ["0", "2"]]\npotential = "0"'
    assert _check(_write(tmp_path, bad)).holds is False


def test_bounds_unbounded_gradient_is_inconclusive(tmp_path):
    spring = 'inertia = [["1", "0"], ["0", "1"]]\npotential = "(q1 - q2)**2"'
    f = _check(_write(tmp_path, spring, claim="el_bounds"))
    assert f.holds is None and "k_v" in f.summary


def test_free_stability_props_2_and_3(tmp_path):
    full = 'inertia = [["2", "1"], ["1", "2"]]\npotential = "q1**2 + q1**4 + (q2 - q1)**2"\ndissipation = [[1, 0], [0, 1]]'
    part = 'inertia = [["2", "0"], ["0", "2"]]\npotential = "q1**2 + q1**4 + (q2 - q1)**2"\ndissipation = [[0, 0], [0, 1]]'
    none = 'inertia = [["2", "1"], ["1", "2"]]\npotential = "q1**2 + q1**4 + (q2 - q1)**2"\ndissipation = [[0, 0], [0, 1]]'
    pend = 'inertia = [["2", "0"], ["0", "2"]]\npotential = "1 - cos(q1) + q2**2"\ndissipation = [[1, 0], [0, 1]]'
    f = _check(_write(tmp_path, full, claim="free_el_stability"))
    assert f.holds is True and "Proposition 2" in f.summary
    f = _check(_write(tmp_path, part, claim="free_el_stability"))
    assert f.holds is True and "Proposition 3" in f.summary
    assert _check(_write(tmp_path, none, claim="free_el_stability")).holds is None  # D not block diagonal
    assert _check(_write(tmp_path, pend, claim="free_el_stability")).holds is False  # q1 = 2 pi: second minimum


def test_observer_without_compensation_under_gravity_is_refused(tmp_path):
    law = ('[controller]\nkind = "pd_observer"\nkp = [9, 9]\nkd = [1, 1]\nlp = [100, 100]\nld = [20, 20]\n'
           'q_d = [0.5, 0]')
    with pytest.raises(SpecError, match="gravity_compensation"):
        load_spec(_write(tmp_path, ARM, law))
    assert load_spec(_write(tmp_path, ARM, law.replace("q_d = [0.5, 0]", "q_d = [0, 0]"))) is not None


def test_dependent_actuation_is_refused(tmp_path):
    with pytest.raises(SpecError, match="full column rank"):
        load_spec(_write(tmp_path, ARM + "\nactuation = [[1, 2], [2, 4]]"))


def test_unbounded_coordinate_inertia_positive_by_sylvester(tmp_path):
    f = _check(_write(tmp_path, 'inertia = [["1 + q1**2", "0"], ["0", "2"]]\npotential = "0"'))
    assert f.holds is True
