"""normalform.config: the shared defaults of the user-facing tolerances, read at call time."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import normalform
from normalform import config
from normalform.continuation import ContinuationSettings
from normalform.errors import OptionError
from normalform.forms import Coefficient, classify

PACKAGE = Path(normalform.__file__).parent


@pytest.fixture(autouse=True)
def _factory_defaults():
    config.reset_defaults()
    yield
    config.reset_defaults()


def test_criticality_rtol_moves_the_verdict_of_a_borderline_point():
    """l1 = -3e-8 on terms of size 1: subcritical... no: supercritical at rtol 1e-9, degenerate at 1e-7."""
    borderline = [Coefficient(1, -3e-8, 1.0)]
    assert classify(borderline).verdict == "supercritical"
    config.set_defaults("criticality", rtol=1e-7)
    assert config.defaults["criticality.rtol"] == 1e-7
    assert classify(borderline).verdict == "degenerate"  # read at call time, not at import
    assert classify(borderline, rtol=1e-9).verdict == "supercritical"  # an explicit value wins
    config.reset_defaults()
    assert classify(borderline).verdict == "supercritical"


def test_continuation_settings_read_config_at_construction():
    assert ContinuationSettings().ds == 0.02
    with config.use_defaults("continuation", ds=0.01, newton_tol=1e-9):
        s = ContinuationSettings()
        assert (s.ds, s.newton_tol) == (0.01, 1e-9)
        assert ContinuationSettings(ds=0.03).ds == 0.03
    assert ContinuationSettings().ds == 0.02  # restored after the block
    with config.use_defaults({"equilibria.newton_tol": 1e-8}):
        from normalform.equilibria import EquilibriumSettings
        assert EquilibriumSettings().newton_tol == 1e-8


def test_unknown_key_suggests_the_closest():
    with pytest.raises(OptionError, match="Did you mean 'criticality'"):
        config.set_defaults("criticalty", rtol=1e-6)
    with pytest.raises(OptionError, match="Did you mean 'criticality.rtol'"):
        config.set_defaults("criticality", rtool=1e-6)
    with pytest.raises(OptionError, match="Did you mean 'continuation.ds'"):
        config.defaults["continuation.dss"]
    with pytest.raises(OptionError, match="must be a float"):
        config.set_defaults("criticality", rtol="small")
    assert config.defaults["criticality.rtol"] == 1e-9  # nothing changed by the refused calls


def _literal_tolerances(source: str, filename: str = "<source>") -> list[str]:
    """``module:function(name=value)`` for every public function (in ``__all__``) whose keyword default
    for a tolerance (a name containing ``tol``) is a float literal below 1e-3."""
    tree = ast.parse(source, filename)
    public: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            if isinstance(node.value, (ast.List, ast.Tuple)):
                public |= {e.value for e in node.value.elts if isinstance(e, ast.Constant)}
    found = []
    for node in tree.body:
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) or node.name not in public:
            continue
        a = node.args
        positional = a.posonlyargs + a.args
        pairs = list(zip(positional[len(positional) - len(a.defaults):], a.defaults))
        pairs += [(k, d) for k, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
        for arg, default in pairs:
            if ("tol" in arg.arg and isinstance(default, ast.Constant) and isinstance(default.value, float)
                    and 0 < default.value < 1e-3):
                found.append(f"{filename}:{node.name}({arg.arg}={default.value!r})")
    return found


def test_no_public_function_has_a_literal_tolerance_default():
    """Public functions take tol=None (the config default, read at call time)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += _literal_tolerances(path.read_text(), str(path.relative_to(PACKAGE)))
    assert found == []


def test_literal_tolerance_check_negative_control():
    """The check catches a synthetic public function with tol=1e-9 (and ignores a private one)."""
    source = '__all__ = ["solve"]\ndef solve(x, *, tol=1e-9, rtol=None):\n    pass\ndef _inner(tol=1e-12):\n    pass\n'
    assert _literal_tolerances(source) == ["<source>:solve(tol=1e-09)"]
