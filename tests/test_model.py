"""Model construction, validation and file loading."""

import numpy as np
import pytest
import sympy as sp

from normalform import System, load_model
from normalform.errors import (
    ModelError,
    ModelFileError,
    NonSmoothError,
    ParameterError,
    UnknownSymbolError,
)
from normalform.model import system_kernels

from conftest import MODELS


def test_from_equations_rebinds_plain_symbols_and_keeps_exact_defaults():
    x, y, mu = sp.symbols("x y mu")  # no assumptions: must be re-bound by name
    m = System.from_equations(["x", "y"], [mu * x - y, x + mu * y], {"mu": "1/3"})
    assert m.defaults["mu"] == sp.Rational(1, 3)
    assert all(s.is_real for s in m.rhs.free_symbols)
    assert m.jacobian == sp.ImmutableMatrix([[m.parameter("mu"), -1], [1, m.parameter("mu")]])


def test_decimal_string_defaults_are_exact():
    m = System.from_equations(["x"], ["-k*x"], {"k": "0.15"})
    assert m.defaults["k"] == sp.Rational(3, 20)


@pytest.mark.parametrize(
    "states, rhs, pars, exc, match",
    [
        (["x", "y"], ["x"], {}, ModelError, "2 states but 1 right-hand sides"),
        (["x", "x"], ["x", "x"], {}, ModelError, "used twice"),
        (["x"], ["-x"], {"x": 1}, ModelError, "used twice"),
        (["x"], ["-k*x"], {"kk": 1}, UnknownSymbolError, "'k'"),
        (["x"], ["-x + foo(x)"], {}, UnknownSymbolError, "'foo'"),
        (["x"], ["-I*x"], {}, ModelError, "imaginary unit"),
        (["x"], ["-x"], {"k": float("nan")}, ModelError, "NaN"),
        (["x"], ["-x*("], {}, ModelFileError, "cannot parse"),
        (["1x"], ["-x"], {}, ModelError, "not a valid identifier"),
    ],
)
def test_from_equations_validation(states, rhs, pars, exc, match):
    with pytest.raises(exc, match=match):
        System.from_equations(states, rhs, pars)


def test_unknown_symbol_suggests_close_name():
    with pytest.raises(UnknownSymbolError, match="did you mean 'k_a3'"):
        System.from_equations(["x"], ["-k_a33*x"], {"k_a3": 1})


def test_mechanical_orderings_and_rhs():
    M = [[2, 0], [0, 1]]
    D = [["c", 0], [0, 0]]
    K = [["k", 0], [0, 1]]
    N = ["e*q1**3", 0]
    for ordering, names in [
        ("displacement_first", ["q1", "q2", "q1_dot", "q2_dot"]),
        ("velocity_first", ["q1_dot", "q2_dot", "q1", "q2"]),
        ("interleaved", ["q1", "q1_dot", "q2", "q2_dot"]),
    ]:
        m = System.from_mechanical(["q1", "q2"], M, D, K, N, parameters={"c": 1, "k": 3, "e": 1}, ordering=ordering)
        assert list(m.state_names) == names
        rhs = dict(zip(m.state_names, m.rhs))
        q1, v1, c, k, e = (sp.Symbol(s, real=True) for s in ("q1", "q1_dot", "c", "k", "e"))
        assert sp.simplify(rhs["q1"] - v1) == 0
        assert sp.simplify(rhs["q1_dot"] - (-c * v1 - k * q1 - e * q1**3) / 2) == 0


def test_mechanical_validation():
    with pytest.raises(ModelError, match="singular"):
        System.from_mechanical(["a", "b"], [[1, 1], [1, 1]], None, [[1, 0], [0, 1]])
    with pytest.raises(ModelError, match="singular at the default"):
        System.from_mechanical(["a", "b"], [[1, 0], [0, "m"]], None, [[1, 0], [0, 1]], parameters={"m": 0})
    with pytest.raises(ModelError, match="must be 2x2"):
        System.from_mechanical(["a", "b"], [[1, 0]], None, [[1, 0], [0, 1]])
    with pytest.raises(ModelError, match="must have 2 entries"):
        System.from_mechanical(["a", "b"], [[1, 0], [0, 1]], None, [[1, 0], [0, 1]], N=[0])
    with pytest.raises(UnknownSymbolError, match="'zz'"):
        System.from_mechanical(["a"], [[1]], [["zz"]], [[1]])
    with pytest.raises(ModelError, match="ordering must be one of"):
        System.from_mechanical(["a"], [[1]], None, [[1]], ordering="random")


def test_forced_mechanical_model_is_not_autonomous():
    m = System.from_mechanical(["x"], [[1]], [[0]], [[1]], F=["cos(t)"])
    assert not m.is_autonomous


def test_parameter_lookup_errors(flutter_rig):
    with pytest.raises(ParameterError, match="Did you mean 'k_a3'"):
        flutter_rig.parameter("k_a33")
    with pytest.raises(ParameterError, match="not a parameter"):
        flutter_rig.with_defaults(speed=3)
    assert flutter_rig.with_defaults(k_a="54.1223").defaults["k_a"] == sp.Rational("54.1223")


def test_nonsmooth_detection():
    m = System.from_equations(["x"], ["-x + Abs(x)**3"], {})
    with pytest.raises(NonSmoothError, match="not smooth"):
        m.check_smooth()


def test_linear_transform_preserves_dynamics():
    m = load_model(MODELS / "lorenz.toml")
    T = [[1, 2, 0], [0, 1, 1], [1, 0, 1]]
    t = m.linear_transform(T)
    y = np.array([0.3, -0.2, 0.5])
    x = np.array(sp.Matrix(T) * sp.Matrix(y), dtype=float).ravel()
    pv = [float(v) for v in m.defaults.values()]
    fx = system_kernels(m).f(x, pv)
    fy = system_kernels(t).f(y, pv)
    assert np.allclose(np.array(sp.Matrix(T), dtype=float) @ fy, fx, rtol=1e-13)


def test_flutter_rig_matches_mechanical_form(flutter_rig):
    """The rig's first-order form solves M p'' + D p' + K p + N = 0 for p''."""
    mech = flutter_rig.mechanical
    subs = {flutter_rig.parameter(k): v for k, v in flutter_rig.defaults.items()}
    rhs = dict(zip(flutter_rig.state_names, flutter_rig.rhs))
    acc = sp.Matrix([rhs["h_dot"], rhs["alpha_dot"], rhs["w_dot"]])
    v = sp.Matrix(mech.velocities)
    q = sp.Matrix(mech.coordinates)
    resid = (mech.M * acc + mech.D * v + mech.K * q + mech.N).xreplace(subs)
    point = {s: sp.Rational(k + 1, 97) for k, s in enumerate(flutter_rig.states)}
    assert all(abs(sp.N(e.xreplace(point), 30)) < 1e-25 for e in resid)
    # Jones' coefficients give phi0 = 1/2 exactly
    assert subs[flutter_rig.parameter("c0")] - subs[flutter_rig.parameter("c1")] - subs[flutter_rig.parameter("c3")] == sp.Rational(1, 2)


# ---------------------------------------------------------------- files
def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """
name = "sl"
states = ["u1", "u2"]
[parameters]
r = 0.0
[equations]
u1 = "r*u1 - u2 - (u1**2 + u2**2)*u1"
u2 = "r*u2 + u1 - (u1**2 + u2**2)*u2"
[hopf]
parameter = "r"
bracket = [-1.0, 1.0]
"""


def test_toml_loads(tmp_path):
    m = load_model(write(tmp_path, GOOD))
    assert m.name == "sl" and m.hopf.parameter == "r" and m.hopf.bracket == (-1.0, 1.0)


def test_toml_undefined_symbol(tmp_path):
    bad = GOOD.replace("r*u1 - u2", "r*u1 - s*u2")
    with pytest.raises(UnknownSymbolError, match=r"m\.toml: equation for u1' uses 's'"):
        load_model(write(tmp_path, bad))


def test_toml_unparsable_expression(tmp_path):
    bad = GOOD.replace('"r*u1 - u2 - (u1**2 + u2**2)*u1"', '"r*u1 - u2 - (u1**2 + u2**2*u1"')
    with pytest.raises(ModelFileError, match="cannot parse"):
        load_model(write(tmp_path, bad))


def test_toml_bifurcation_parameter_not_in_model(tmp_path):
    bad = GOOD.replace('parameter = "r"', 'parameter = "mu"')
    with pytest.raises(ParameterError, match="hopf.parameter 'mu' is not a parameter of model 'sl'"):
        load_model(write(tmp_path, bad))


def test_toml_structural_errors(tmp_path):
    with pytest.raises(ModelFileError, match="not valid TOML"):
        load_model(write(tmp_path, "states = [", "a.toml"))
    with pytest.raises(ModelFileError, match="missing required key 'equations'"):
        load_model(write(tmp_path, 'states = ["x"]', "b.toml"))
    with pytest.raises(ModelFileError, match="no equation for state"):
        load_model(write(tmp_path, 'states = ["x", "y"]\n[equations]\nx = "-x"\n', "c.toml"))
    with pytest.raises(ModelFileError, match="unknown key"):
        load_model(write(tmp_path, GOOD + "\n[extra]\na = 1\n", "d.toml"))
    with pytest.raises(ModelFileError, match="lo < hi"):
        load_model(write(tmp_path, GOOD.replace("[-1.0, 1.0]", "[1.0, -1.0]"), "e.toml"))
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "missing.toml")


def test_python_model_file_must_define_model(tmp_path):
    p = write(tmp_path, "x = 1\n", "nomodel.py")
    with pytest.raises(ModelFileError, match="module-level `model"):
        load_model(p)


def test_all_shipped_models_load():
    for path in sorted(MODELS.iterdir()):
        if path.suffix in (".py", ".toml"):
            m = load_model(path)
            assert m.hopf is not None, path
            m.check_smooth()
