"""The spec loader and the TOML line scanner: every refusal names file, key path and line; good specs
build the model (and closed loop) a control engineer would write down by hand."""

import textwrap

import pytest
import sympy as sp

from nlverify.errors import SpecError
from nlverify.pipeline import load_spec
from nlverify.spec.source import _scan_lines, read_source

BASE = """\
[design]
name = "pendulum"

[parameters]
k = 2
c = 3

[plant]
kind = "control_affine"
states = ["x1", "x2"]
inputs = ["u"]
f = ["x2", "-sin(x1)"]
g = [["0"], ["1"]]

[controller]
kind = "static"
u = ["-k*x1 - c*x2"]

[[claims]]
id = "les"
kind = "local_exponential_stability"
"""


def error(write_spec, text) -> SpecError:
    path = write_spec(text)
    with pytest.raises(SpecError) as info:
        load_spec(path, display="spec.toml")
    err = info.value
    assert err.file == "spec.toml"
    assert "Traceback" not in str(err)
    return err


def line_of(text, fragment):
    """The 1-based line of the first line containing ``fragment`` (independent of the scanner)."""
    for i, line in enumerate(textwrap.dedent(text).splitlines(), 1):
        if fragment in line:
            return i
    raise AssertionError(fragment)


def test_base_spec_loads_with_the_hand_written_closed_loop(write_spec):
    spec = load_spec(write_spec(BASE))
    x1, x2 = spec.model.plant.states
    k, c = sp.symbols("k c", real=True)
    F = spec.model.closed_loop.f
    assert sp.simplify(F[0] - x2) == 0
    assert sp.simplify(F[1] - (-sp.sin(x1) - k * x1 - c * x2)) == 0
    assert spec.model.parameters == {k: 2, c: 3}


# -- unknown keys, shapes, names ------------------------------------------------------------------------
def test_unknown_key_names_key_and_line_and_suggests(write_spec):
    text = BASE.replace('g = [["0"], ["1"]]', 'g = [["0"], ["1"]]\nfx = ["1"]')
    err = error(write_spec, text)
    assert err.key == "plant.fx" and err.line == line_of(text, "fx =")
    assert "unknown key 'fx'" in str(err) and "Did you mean 'f'" in str(err)
    assert str(err).startswith(f"spec.toml:{err.line}: plant.fx:")


def test_misspelt_required_table_points_at_the_typo(write_spec):
    text = BASE.replace("[design]", "[desing]")
    err = error(write_spec, text)
    assert "missing required key 'design'" in str(err) and "Found 'desing' on line 1" in str(err)


def test_unknown_claim_option_is_refused(write_spec):
    err = error(write_spec, BASE + 'expcet = false\n')
    assert err.key == "claims[0].expcet" and "Did you mean 'expect'" in str(err)
    assert err.line == line_of(BASE + 'expcet = false\n', "expcet")


def test_f_of_wrong_length(write_spec):
    text = BASE.replace('f = ["x2", "-sin(x1)"]', 'f = ["x2"]')
    err = error(write_spec, text)
    assert err.key == "plant.f" and err.line == line_of(text, "f = [")
    assert "has 1 entries; expected 2" in str(err)


def test_g_not_n_by_m(write_spec):
    text = BASE.replace('g = [["0"], ["1"]]', 'g = [["0"], ["1"], ["2"]]')
    assert "has 3 rows; expected 2" in str(error(write_spec, text))
    text = BASE.replace('g = [["0"], ["1"]]', 'g = [\n  ["0"],\n  ["1", "2"],\n]')
    err = error(write_spec, text)
    assert err.key == "plant.g[1]" and err.line == line_of(text, '["1", "2"]')
    assert "row 1 has 2 entries; expected 1" in str(err)
    text = BASE.replace('g = [["0"], ["1"]]', 'g = ["0", "1"]')
    assert "row 0 is a string; expected an array" in str(error(write_spec, text))


def test_duplicate_and_clashing_names(write_spec):
    err = error(write_spec, BASE.replace('states = ["x1", "x2"]', 'states = ["x1", "x1"]'))
    assert err.key == "plant.states[1]" and "duplicate name 'x1'" in str(err)
    err = error(write_spec, BASE.replace('states = ["x1", "x2"]', 'states = ["x1", "k"]'))
    assert "'k' is already declared as a parameter" in str(err)
    err = error(write_spec, BASE.replace('inputs = ["u"]', 'inputs = ["x2"]'))
    assert err.key == "plant.inputs[0]" and "already declared as a state" in str(err)


@pytest.mark.parametrize("name", ["sin", "t", "pi", "E", "sat"])
def test_reserved_names(write_spec, name):
    err = error(write_spec, BASE.replace('states = ["x1", "x2"]', f'states = ["x1", "{name}"]'))
    assert err.key == "plant.states[1]" and "reserved" in str(err)
    err = error(write_spec, BASE.replace("k = 2", f"{name} = 2"))
    assert err.key == f"parameters.{name}" and "reserved" in str(err)


def test_python_keywords_cannot_be_names(write_spec):
    err = error(write_spec, BASE.replace('states = ["x1", "x2"]', 'states = ["x1", "lambda"]'))
    assert "keyword" in str(err)
    err = error(write_spec, BASE.replace("k = 2", "None = 2"))
    assert "keyword" in str(err)


@pytest.mark.parametrize("value, fragment", [
    ("true", "expected a number, got a boolean"),
    ('"2"', "expected a number, got a string"),
    ("[2]", "expected a number, got an array"),
    ("nan", "finite"),
    ("inf", "finite"),
    ("1979-05-27", "expected a number, got a date"),
])
def test_parameters_must_be_numbers(write_spec, value, fragment):
    text = BASE.replace("k = 2", f"k = {value}")
    err = error(write_spec, text)
    assert err.key == "parameters.k" and fragment in str(err) and err.line == line_of(text, "k = ")


def test_booleans_in_expressions_are_refused(write_spec):
    err = error(write_spec, BASE.replace('f = ["x2", "-sin(x1)"]', 'f = ["x2", true]'))
    assert err.key == "plant.f[1]" and "expected an expression as a string" in str(err)


def test_hostile_expression_in_a_spec_is_located(write_spec):
    text = BASE.replace('f = ["x2", "-sin(x1)"]', 'f = [\n  "x2",\n  "__import__(\'os\').system(\'id\')",\n]')
    err = error(write_spec, text)
    assert err.key == "plant.f[1]" and err.line == line_of(text, "__import__")


def test_unknown_name_in_an_expression_has_did_you_mean(write_spec):
    err = error(write_spec, BASE.replace('u = ["-k*x1 - c*x2"]', 'u = ["-kk*x1 - c*x2"]'))
    assert err.key == "controller.u[0]" and "Did you mean 'k'" in str(err)


# -- equilibria ---------------------------------------------------------------------------------------
OPEN = """\
[design]
name = "shifted"
[plant]
kind = "ode"
states = ["x1", "x2"]
f = ["x2", "1 - x1"]
[[claims]]
id = "c"
kind = "hurwitz"
matrix = "A"
linearization = true
"""


def test_default_origin_that_is_not_an_equilibrium_without_controller(write_spec):
    err = error(write_spec, OPEN)
    assert "default equilibrium [0, 0] is not an equilibrium of the plant" in str(err)
    assert "dx2/dt = 1" in str(err) and err.key == "plant.f[1]"
    assert err.line == line_of(OPEN, "f = [")


def test_declared_equilibrium_that_is_one_loads_and_one_that_is_not_fails(write_spec):
    good = OPEN.replace('f = ["x2", "1 - x1"]', 'f = ["x2", "1 - x1"]\nequilibrium = [1, 0]')
    load_spec(write_spec(good))
    bad = OPEN.replace('f = ["x2", "1 - x1"]', 'f = ["x2", "1 - x1"]\nequilibrium = [2, 0]')
    err = error(write_spec, bad)
    assert "declared equilibrium [2, 0]" in str(err) and "dx2/dt = -1" in str(err)
    assert err.key == "plant.equilibrium" and err.line == line_of(bad, "equilibrium =")


def test_equilibrium_of_the_closed_loop_with_a_controller(write_spec):
    # f(0) + G u(0) = (0, 1 + u(0)): the controller's offset -1 makes the origin an equilibrium
    text = BASE.replace('"-sin(x1)"', '"1 - sin(x1)"')
    err = error(write_spec, text)
    assert "not an equilibrium of the closed loop" in str(err) and "dx2/dt = 1" in str(err)
    load_spec(write_spec(text.replace('u = ["-k*x1 - c*x2"]', 'u = ["-1 - k*x1 - c*x2"]')))


def test_equilibrium_with_irrational_values_is_decided_exactly(write_spec):
    text = OPEN.replace('"1 - x1"', '"sqrt(2) - x1"').replace("linearization = true", "linearization = true")
    load_spec(write_spec(text.replace('f = ["x2", "sqrt(2) - x1"]',
                                           'f = ["x2", "sqrt(2) - x1"]\nequilibrium = ["2/sqrt(2)", 0]')))
    err = error(write_spec, text.replace('f = ["x2", "sqrt(2) - x1"]',
                                       'f = ["x2", "sqrt(2) - x1"]\nequilibrium = [1.4142135623730951, 0]'))
    assert "is not an equilibrium" in str(err)


# -- dynamic controllers and LTI loops ----------------------------------------------------------------
DYNAMIC = """\
[design]
name = "observer-by-hand"
[parameters]
k1 = 1
k2 = 2
l1 = 3
l2 = 4
[plant]
kind = "control_affine"
states = ["x1", "x2"]
inputs = ["u"]
f = ["x2", "0"]
g = [["0"], ["1"]]
outputs = ["x1"]
output_names = ["y"]
[controller]
kind = "dynamic"
states = ["z1", "z2"]
f = ["z2 + l1*(y - z1)", "u + l2*(y - z1)"]
u = ["-k1*z1 - k2*z2"]
[[claims]]
id = "les"
kind = "local_exponential_stability"
"""


def test_dynamic_controller_may_use_the_input_and_the_loop_substitutes_it(write_spec):
    spec = load_spec(write_spec(DYNAMIC))
    x1, x2, z1, z2 = spec.model.closed_loop.states
    k1, k2, l1, l2 = sp.symbols("k1 k2 l1 l2", real=True)
    law = -k1 * z1 - k2 * z2
    expected = [x2, law, z2 + l1 * (x1 - z1), law + l2 * (x1 - z1)]  # y = x1, u = the law
    assert [sp.simplify(a - b) for a, b in zip(spec.model.closed_loop.f, expected)] == [0] * 4


def test_static_controller_may_not_use_the_input(write_spec):
    err = error(write_spec, BASE.replace('u = ["-k*x1 - c*x2"]', 'u = ["-u"]'))
    assert err.key == "controller.u[0]" and "unknown name 'u'" in str(err)


def test_controller_on_a_plant_without_inputs(write_spec):
    text = OPEN.replace("[[claims]]", '[controller]\nkind = "static"\nu = []\n[[claims]]')
    assert "no inputs" in str(error(write_spec, text))


LTI = """\
[design]
name = "di"
[parameters]
a = 1
[plant]
kind = "lti"
A = [[0, 1], [0, "-a"]]
B = [[0], [1]]
C = [[1, 0]]
K = [[2, 3]]
L = [[5], [6]]
[[claims]]
id = "les"
kind = "local_exponential_stability"
"""


def test_lti_plant_builds_the_observer_loop_of_eqs_9_to_12(write_spec):
    spec = load_spec(write_spec(LTI))
    loop = spec.model.closed_loop
    assert [s.name for s in loop.states] == ["x1", "x2", "x1_hat", "x2_hat"]
    A = sp.Matrix([[0, 1], [0, -1]]); B = sp.Matrix([0, 1]); C = sp.Matrix([[1, 0]])
    K = sp.Matrix([[2, 3]]); L = sp.Matrix([5, 6])
    # x' = A x - B K x_hat;  x_hat' = L C x + (A - B K - L C) x_hat   (Eqs. (6), (9), (12))
    expected = sp.Matrix(sp.BlockMatrix([[A, -B * K], [L * C, A - B * K - L * C]]).as_explicit())
    assert sp.Matrix(spec.model.numeric(loop.jacobian())) == expected


def test_lti_plant_with_K_only_builds_u_equals_minus_Kx(write_spec):
    spec = load_spec(write_spec(LTI.replace("L = [[5], [6]]\n", "")))
    loop = spec.model.closed_loop
    assert loop.n == 2
    assert sp.Matrix(spec.model.numeric(loop.jacobian())) == sp.Matrix([[0, 1], [-2, -4]])


def test_lti_shape_errors(write_spec):
    assert "expected a square matrix" in str(error(write_spec, LTI.replace("A = [[0, 1], [0, \"-a\"]]",
                                                                         "A = [[0, 1]]")))
    err = error(write_spec, LTI.replace("K = [[2, 3]]", "K = [[2, 3, 4]]"))
    assert err.key == "plant.K[0]" and "expected 2" in str(err)
    err = error(write_spec, LTI.replace("C = [[1, 0]]\n", ""))
    assert err.key == "plant.L" and "needs an output matrix C" in str(err)


def test_observer_state_names_may_not_clash(write_spec):
    err = error(write_spec, LTI.replace("a = 1", "a = 1\nx1_hat = 3"))
    assert "x1_hat" in str(err) and err.key == "plant.L"


# -- claims -------------------------------------------------------------------------------------------
def test_claim_errors(write_spec):
    err = error(write_spec, BASE.replace('kind = "local_exponential_stability"', 'kind = "local_exponential_stabilty"'))
    assert err.key == "claims[0].kind" and "Did you mean 'local_exponential_stability'" in str(err)
    text = BASE + '[[claims]]\nid = "les"\nkind = "local_exponential_stability"\n'
    err = error(write_spec, text)
    assert "duplicate claim id 'les'" in str(err) and err.key == "claims[1].id"
    assert err.line == len(textwrap.dedent(text).splitlines()) - 1
    err = error(write_spec, BASE.split("[[claims]]")[0])
    assert "makes no claims" in str(err)
    err = error(write_spec, BASE.replace("[[claims]]", "[claims]"))
    assert "expected an array of tables" in str(err)


# -- file-level errors --------------------------------------------------------------------------------
def test_toml_syntax_error_has_a_line(write_spec):
    text = BASE.replace('inputs = ["u"]', 'inputs = ["u"')
    err = error(write_spec, text)
    assert err.line is not None and "invalid TOML" in str(err)


def test_non_utf8_bytes_are_located(write_spec):
    raw = BASE.encode().replace(b'"pendulum"', b'"pend\xffulum"')
    err = error(write_spec, raw)
    assert err.line == 2 and "not valid UTF-8" in str(err)


def test_nul_in_the_file(write_spec):
    err = error(write_spec, BASE.encode().replace(b"c = 3", b"c = \x003"))
    assert err.line == line_of(BASE, "c = 3")


def test_bom_is_accepted(write_spec):
    load_spec(write_spec(b"\xef\xbb\xbf" + BASE.encode()))


def test_missing_file(tmp_path):
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "nope.toml")
    assert "cannot read the file" in str(info.value)


def test_toml_numbers_are_exact_as_written(write_spec):
    spec = load_spec(write_spec(BASE.replace("k = 2", "k = 0.1000000000000000055511151231257827")))
    k = sp.Symbol("k", real=True)
    assert spec.model.parameters[k] == sp.Rational("0.1000000000000000055511151231257827")


# -- the line scanner ---------------------------------------------------------------------------------
SCAN = '''\
# comment
title = "a # not a comment"
[plant]
kind = "lti"   # trailing
A = [
  [0, 1],   # row 0
  [-2, -3],
]
note = """multi
line "string"
"""
B = [[0],
     [1]]
t = {a = 1, b = "x"}
[[claims]]
id = "one"
[[claims]]
id = "two"
[claims.options]
depth = 3
[[claims]]
id = "three"
"dotted.key" = 1
x.y = 2
'''


def test_scanner_lines_for_tables_keys_elements_and_arrays_of_tables():
    lines = _scan_lines(SCAN)
    expect = {
        ("title",): 2,
        ("plant",): 3,
        ("plant", "kind"): 4,
        ("plant", "A"): 5,
        ("plant", "A", 0): 6,
        ("plant", "A", 0, 1): 6,
        ("plant", "A", 1): 7,
        ("plant", "note"): 9,
        ("plant", "B"): 12,
        ("plant", "B", 1): 13,
        ("plant", "B", 1, 0): 13,
        ("plant", "t"): 14,
        ("plant", "t", "b"): 14,
        ("claims",): 15,
        ("claims", 0): 15,
        ("claims", 0, "id"): 16,
        ("claims", 1): 17,
        ("claims", 1, "id"): 18,
        ("claims", 1, "options"): 19,
        ("claims", 1, "options", "depth"): 20,
        ("claims", 2): 21,
        ("claims", 2, "id"): 22,
        ("claims", 2, "dotted.key"): 23,
        ("claims", 2, "x", "y"): 24,
    }
    for path, line in expect.items():
        assert lines.get(path) == line, (path, lines.get(path), line)


def test_scanner_agrees_with_tomllib_on_the_structure(write_spec):
    source = read_source(write_spec(SCAN))
    assert source.data["claims"][1]["options"]["depth"] == 3
    assert source.line(("claims", 1, "options", "depth")) == 20
    assert source.line(("plant", "A", 1, 0)) == 7  # falls back to the nearest recorded ancestor


def test_scanner_never_raises_on_garbage():
    for text in ["[", "[[", "a = [", 'a = "', "a = '''", "= = =", "\x00", "[a]]\n[[b]"]:
        assert isinstance(_scan_lines(text), dict)


# -- every key-level error is located --------------------------------------------------------------
MUTATIONS = [
    ('name = "pendulum"', 'name = "Pendulum"'),
    ('name = "pendulum"', 'name = 3'),
    ('k = 2', 'k = "x"'),
    ('kind = "control_affine"', 'kind = "control-affine"'),
    ('states = ["x1", "x2"]', 'states = "x1"'),
    ('states = ["x1", "x2"]', 'states = []'),
    ('states = ["x1", "x2"]', 'states = ["x 1", "x2"]'),
    ('inputs = ["u"]', 'inputs = ["u", "u"]'),
    ('f = ["x2", "-sin(x1)"]', 'f = ["x2", "-sin(x1) +"]'),
    ('f = ["x2", "-sin(x1)"]', 'f = ["x2", "x3"]'),
    ('f = ["x2", "-sin(x1)"]', 'f = "x2"'),
    ('g = [["0"], ["1"]]', 'g = [["0"], [1, 2]]'),
    ('g = [["0"], ["1"]]', 'g = [["0"], "1"]'),
    ('g = [["0"], ["1"]]', 'g = [["0"], ["1"]]\noutputs = ["y1"]'),
    ('g = [["0"], ["1"]]', 'g = [["0"], ["1"]]\nequilibrium = [0]'),
    ('kind = "static"', 'kind = "pid2"'),
    ('u = ["-k*x1 - c*x2"]', 'u = ["-k*x1", "0"]'),
    ('u = ["-k*x1 - c*x2"]', 'u = ["-k*x1 - c*x2"]\nstates = ["z"]'),
    ('id = "les"', 'id = "has space"'),
    ('id = "les"', 'id = "les"\nexpect = "yes"'),
    ('kind = "local_exponential_stability"', 'kind = 5'),
]


@pytest.mark.parametrize("old, new", MUTATIONS)
def test_every_error_names_file_key_and_line(write_spec, old, new):
    assert old in BASE
    err = error(write_spec, BASE.replace(old, new, 1))
    assert err.key and err.line, str(err)
    assert "Traceback" not in str(err)
    assert str(err).startswith(f"spec.toml:{err.line}: {err.key}: ")


def test_oversized_file_is_refused_without_reading_it_all(tmp_path):
    from nlverify.spec.source import MAX_FILE_BYTES

    path = tmp_path / "big.toml"
    path.write_text(BASE + "#" * (MAX_FILE_BYTES + 10), encoding="utf-8")
    with pytest.raises(SpecError, match="more than"):
        load_spec(path)


def test_static_controller_with_states_suggests_dynamic(write_spec):
    err = error(write_spec, BASE.replace('u = ["-k*x1 - c*x2"]', 'u = ["-k*x1 - c*x2"]\nstates = ["z"]'))
    assert err.key == "controller.states" and 'kind = "dynamic"' in str(err)
