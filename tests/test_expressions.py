"""Text is data: the expression parser never evaluates Python (issue 17).

* a table of hostile strings is refused, with a message naming the construct, in TOML
  equations, parameter values, ``[hopf]`` entries and ``--set`` (in-process and once in a
  subprocess), and two markers show that nothing ran: the file each payload would create
  does not exist, and an audit hook saw no code object executed from text;
* the markers can fire: the old parser (``sympy.parse_expr``, as model.py used it) runs the
  same kind of payload and both markers go off (negative control);
* every expression and value in the shipped models and in the test suite (collected from
  the files) parses to exactly the SymPy expression the old parser gave, and random
  well-formed expressions round-trip identically (hypothesis);
* the limits (length, nodes, depth, exponents, digits) give clear errors, not hangs.
"""

import ast
import importlib
import contextlib
import doctest
import json
import re
import runpy
import signal
import subprocess
import sys
import tomllib

import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sympy.core.function import AppliedUndef
from sympy.parsing.sympy_parser import parse_expr, standard_transformations

import normalform.model._expressions as expressions
from normalform import load_model
from normalform.cli import HANDLERS, main
from normalform.errors import ModelError, ModelFileError, UnknownNameError, UnknownSymbolError
from normalform.model import CONSTANTS, FUNCTIONS, parse_expression
from normalform.model._expressions import parse_number
from normalform.model._expressions import MAX_CHOICES, MAX_DEPTH, MAX_EXPONENT
from normalform.model._system import _to_expr

from conftest import MODELS, ROOT

X, Y, MU = (sp.Symbol(n, real=True) for n in ("x", "y", "mu"))
NAMES = {"x": X, "y": Y, "mu": MU}


# ---------------------------------------------------------------------- the old parser (reference)
def old_parse(text, symbols):
    """sympy's parse_expr as model.py called it before issue 17 (it evaluates Python)."""
    return parse_expr(text, local_dict=dict(symbols), transformations=standard_transformations)


def old_to_expr(text, symbols):
    """model._to_expr before issue 17: parse_expr, then re-binding (xreplace rebuilds the tree)."""
    expr = old_parse(text, symbols)
    if not isinstance(expr, sp.Basic):
        raise ValueError(f"{text!r} is not a scalar expression")
    rebind = {s: symbols[s.name] for s in expr.free_symbols if isinstance(s, sp.Symbol) and s.name in symbols}
    return expr.xreplace(rebind) if rebind else expr


def old_parse_value(text):
    """model._parse_value of a string before issue 17: Rational first, else parse_expr without names."""
    try:
        e = sp.Rational(text.strip())
    except (TypeError, ValueError):
        e = old_to_expr(text, {})
    if not isinstance(e, sp.Expr) or e.free_symbols or not e.is_number or e.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ValueError(f"{text!r} is not a finite number")
    return e


def old_rejects(expr) -> bool:
    """What the old pipeline refused after parsing: no scalar expression, undefined functions."""
    return (not isinstance(expr, sp.Expr) or isinstance(expr, (sp.core.relational.Relational, sp.Tuple))
            or bool(expr.atoms(AppliedUndef)))


# ---------------------------------------------------------------------- markers that something ran
_EVENTS: list = []
_RECORDING: list = []


def _audit(event, args):
    if not _RECORDING:
        return
    if event == "exec":  # a code object run; imports run module code from files, text runs "<string>"
        filename = getattr(args[0], "co_filename", "") if args else ""
        if not str(filename).endswith(".py"):
            _EVENTS.append((event, filename))
    elif event in ("os.system", "subprocess.Popen", "os.posix_spawn", "os.exec", "builtins.input",
                   "builtins.breakpoint"):
        _EVENTS.append((event, args))
    elif event == "open" and args and "PWNED" in str(args[0]):
        _EVENTS.append((event, args[0]))


sys.addaudithook(_audit)


@contextlib.contextmanager
def nothing_runs(marker):
    """Fails if, inside the block, text was executed as Python or the marker file appeared."""
    _EVENTS.clear()
    _RECORDING.append(True)
    try:
        yield
    finally:
        _RECORDING.clear()
    assert not _EVENTS, f"Python ran while parsing: {_EVENTS}"
    assert not marker.exists(), "the payload ran: the marker file exists"


@contextlib.contextmanager
def no_hang(seconds=30):
    """Turns a hang into a failure (a guard, not a timing: the limits must stop the work at once)."""
    def expire(*_):
        raise TimeoutError("parsing did not finish: a limit is missing")
    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture
def marker(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    parse_expression("x + 1", NAMES)  # warm-up: lazy imports are done before recording
    # The command line imports its handler (and through it the mathematics) only when a subcommand
    # runs, and class creation (dataclasses) executes generated "<string>" code: import them all
    # first, so that the recording sees only what parsing the user's text runs.
    for target in HANDLERS.values():
        importlib.import_module(target.partition(":")[0])
    return tmp_path / "PWNED"


# ---------------------------------------------------------------------- the hostile table
# (id, payload, a fragment the message must contain); M is the marker file each payload would create
M = "PWNED"
HOSTILE = [
    ("import", f"__import__('os').system('touch {M}')", "'__import__'"),
    ("issue", f"mu*x - y + __import__('os').system('touch {M}') * 0", "'__import__'"),
    ("eval", f"eval(\"__import__('os').system('touch {M}')\")", "'eval'"),
    ("exec", f"exec(\"open('{M}', 'w')\")", "'exec'"),
    ("open", f"open('{M}', 'w')", "'open'"),
    ("compile", f"compile(\"open('{M}', 'w')\", '', 'exec')", "'compile'"),
    ("getattr", f"getattr(__import__('os'), 'system')('touch {M}')", "'getattr'"),
    ("lambda", f"(lambda: open('{M}', 'w'))()", "a lambda"),
    ("listcomp", f"[open('{M}', 'w') for _ in (1,)]", "a comprehension"),
    ("setcomp", f"{{open('{M}', 'w') for _ in (1,)}}", "a comprehension"),
    ("dictcomp", f"{{k: open('{M}', 'w') for k in (1,)}}", "a comprehension"),
    ("genexp", f"sum(open('{M}', 'w') for _ in (1,))", "a generator expression"),
    ("mro", f"[c for c in ().__class__.__mro__[1].__subclasses__() if c.__name__ == 'FileIO'][0]('{M}', 'w')",
     "a comprehension"),
    ("class-mro", "().__class__.__mro__", "attribute access '.__class__'"),
    ("globals", f"exp.eval.__globals__['__builtins__']['open']('{M}', 'w')", "attribute access '.eval'"),
    ("builtins", "__builtins__", "'__builtins__'"),
    ("globals-call", f"globals()['__builtins__'].open('{M}', 'w')", "'globals'"),
    ("keyword", f"Piecewise((x, True), evaluate=__import__('os').system('touch {M}'))", "keyword argument 'evaluate='"),
    ("kwargs", f"exp(x, **{{'evaluate': open('{M}', 'w')}})", "'**' argument"),
    ("starred", f"exp(*[open('{M}', 'w')])", "starred argument"),
    ("sympify", f"sympify(\"open('{M}', 'w')\")", "'sympify'"),
    ("S", f"S(\"open('{M}', 'w')\")", "'S'"),
    ("fstring", f"f\"{{open('{M}', 'w')}}\"", "an f-string"),
    ("walrus", f"(o := __import__('os')).system('touch {M}')", "':='"),
    ("ifexp", f"open('{M}', 'w') if x else x", "conditional expression"),
    ("boolop", f"x or open('{M}', 'w')", "'or'"),
    ("subscript", "x[0]", "a subscript"),
    ("semicolon", f"x; open('{M}', 'w')", "cannot parse"),
    ("newline", f"x\nopen('{M}', 'w')", "cannot parse"),
    ("input", "input()", "'input'"),
    ("breakpoint", "breakpoint()", "'breakpoint'"),
    ("fullwidth-import", f"__ｉｍｐｏｒｔ__('os').system('touch {M}')", "look-alike"),
    ("fullwidth-eval", f"ｅｖａｌ(\"open('{M}', 'w')\")", "look-alike"),
    ("fullwidth-exp", "ｅｘｐ(x)", "look-alike"),
    ("cyrillic-exp", "\u0435xp(x)", "CYRILLIC SMALL LETTER IE"),
    ("huge-power", "10**10**10", "exceeds the limit"),
    ("tower", "2**(2**(2**(2**(2**5))))", "exceeds the limit"),
    ("exp-log", "exp(1000*log(10**999))", "digits"),
    ("big-base", "(10**999)**1000", "digits"),
    ("float-exponent", "1e100000000", "exceeds the limit"),
    ("deep", "sin(" * 100 + "x" + ")" * 100, "nested more than"),
    ("unary-chain", "-" * 5000 + "x", "nested"),
    ("parentheses", "(" * 300 + "x" + ")" * 300, "cannot parse"),
    ("long", "x+" * 15000 + "x", "characters"),
    ("huge-int", "1" * 1200, "digits"),
    ("many-choices", "Max(" + ", ".join(f"sin(x)*{i} + x**2*cos(x)" for i in range(40)) + ")", "Max, Min and Piecewise"),
]


def _toml_str(s):
    return json.dumps(s, ensure_ascii=False)  # a TOML basic string


def _model(tmp_path, equation="mu*x - y", value="0", name="evil.toml"):
    p = tmp_path / name
    p.write_text(f'states = ["x", "y"]\n[parameters]\nmu = {value}\n[equations]\nx = {_toml_str(equation)}\n'
                 'y = "x + mu*y"\n[hopf]\nparameter = "mu"\nbracket = [-1.0, 1.0]\n')
    return p


def test_hostile_table_is_large_and_varied():
    assert len(HOSTILE) >= 30 and len({h[0] for h in HOSTILE}) == len(HOSTILE)


@pytest.mark.parametrize("payload, fragment", [h[1:] for h in HOSTILE], ids=[h[0] for h in HOSTILE])
def test_hostile_equation_in_toml(tmp_path, marker, payload, fragment):
    path = _model(tmp_path, equation=payload)
    with nothing_runs(marker), no_hang(), pytest.raises(ModelFileError) as err:
        load_model(path)
    msg = str(err.value)
    assert fragment in msg and "evil.toml: equation for x'" in msg


@pytest.mark.parametrize("payload, fragment", [h[1:] for h in HOSTILE], ids=[h[0] for h in HOSTILE])
def test_hostile_parameter_value_in_toml(tmp_path, marker, payload, fragment):
    path = _model(tmp_path, value=_toml_str(payload))
    with nothing_runs(marker), no_hang(), pytest.raises(ModelFileError) as err:
        load_model(path)
    msg = str(err.value)
    assert "evil.toml: value of parameter 'mu'" in msg and fragment in msg


@pytest.mark.parametrize("payload, fragment", [h[1:] for h in HOSTILE], ids=[h[0] for h in HOSTILE])
def test_hostile_set_option_in_process(marker, capsys, payload, fragment):
    with nothing_runs(marker), no_hang():
        code = main(["report", str(MODELS / "stuart_landau.toml"), "--set", f"c3r={payload}"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("normalform: error: --set c3r") and err.count("\n") == 1


def test_hostile_set_option_in_a_subprocess(tmp_path):
    """The issue's reproducer, as a user types it: exit status 2, one line, no file created."""
    res = subprocess.run(
        [sys.executable, "-m", "normalform", "report", str(MODELS / "stuart_landau.toml"),
         "--set", "c3r=__import__('os').system('touch PWNED')*0-1"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.startswith("normalform: error: --set c3r") and "'__import__'" in res.stderr
    assert not (tmp_path / "PWNED").exists()


@pytest.mark.parametrize("argv", [
    ["continue", "MODEL", "--to", "1"],
    ["identify", "nonlinear", "MODEL", "lco.csv"],
])
def test_hostile_set_in_continue_and_identify(marker, capsys, argv):
    argv = [str(MODELS / "stuart_landau.toml") if a == "MODEL" else a for a in argv]
    with nothing_runs(marker):
        code = main(argv + ["--set", f"r=open('{M}', 'w')"])
    assert code == 2 and "'open'" in capsys.readouterr().err


def test_hostile_symbolic_and_set_name(marker, capsys):
    toml = str(MODELS / "stuart_landau.toml")
    with nothing_runs(marker):
        code = main(["report", toml, "--symbolic", f"c3r,__import__('os').system('touch {M}')"])
        assert code == 2 and "--symbolic" in capsys.readouterr().err
        code = main(["report", toml, "--set", f"__import__('os').system('touch {M}')=1"])
        assert code == 2 and "not a plain name" in capsys.readouterr().err


def test_hostile_hopf_entries_are_refused(tmp_path, marker):
    payload = _toml_str(f"__import__('os').system('touch {M}')")
    base = _model(tmp_path).read_text()
    cases = {
        "parameter": base.replace('parameter = "mu"', f"parameter = {payload}"),
        "bracket": base.replace("bracket = [-1.0, 1.0]", f'bracket = [{payload}, "1"]'),
        "guess": base.replace("bracket = [-1.0, 1.0]", f"guess = {payload}"),
        "equilibrium": base + f"equilibrium = {{ x = {payload}, y = 0.0 }}\n",
    }
    for key, text in cases.items():
        p = tmp_path / f"h_{key}.toml"
        p.write_text(text)
        with nothing_runs(marker), pytest.raises(ModelFileError, match=rf"\[hopf\] {key}"):
            load_model(p)


def test_hopf_entries_may_be_exact_strings(tmp_path):
    text = _model(tmp_path).read_text().replace("bracket = [-1.0, 1.0]", 'bracket = ["-1/2", "pi/4"]')
    text += 'equilibrium = { x = "1/8", y = 0 }\n'
    (tmp_path / "s.toml").write_text(text)
    h = load_model(tmp_path / "s.toml").hopf
    assert h.bracket == (-0.5, float(sp.pi / 4)) and dict(h.equilibrium) == {"x": 0.125, "y": 0.0}


def test_identification_table_is_tolerated_and_not_evaluated(tmp_path, marker):
    payload = _toml_str(f"__import__('os').system('touch {M}')")
    text = _model(tmp_path).read_text() + (
        "\n[identification]\nmethod = \"lco amplitudes\"\nparameters = [\"mu\"]\n"
        f"values = [0.5]\nstderr = [0.01]\ncovariance = [[1e-4]]\ndata = {payload}\nnote = {payload}\n")
    (tmp_path / "identified.toml").write_text(text)
    with nothing_runs(marker):
        m = load_model(tmp_path / "identified.toml")
    assert m.parameter_names == ("mu",)
    (tmp_path / "bad.toml").write_text("identification = 3\n" + _model(tmp_path).read_text())
    with pytest.raises(ModelFileError, match=r"\[identification\] must be a table"):
        load_model(tmp_path / "bad.toml")


def test_report_documents_are_rendered_without_evaluating_them(marker):
    """render_snf_tex may be given a JSON document from anywhere: same LaTeX as before, payloads stay text."""
    from normalform.forms._simplest import snf_report_entries
    from normalform.model import latex_of
    from normalform.reporting._render import render_snf_tex

    doc = snf_report_entries(load_model(MODELS / "brusselator.toml"), None, 3)
    polar = doc["normal_form"]["polar_form"]
    assert any(sp.latex(sp.sympify(polar["dR/dtau"])) in line for line in render_snf_tex(doc, latex_of))
    polar["dR/dtau"] = f"R + __import__('os').system('touch {M}')"
    with nothing_runs(marker):
        tex = "\n".join(render_snf_tex(doc, latex_of))
    assert "\\_\\_import" in tex


def test_markers_fire_on_the_old_parser(marker):
    """Negative control: sympy's parse_expr, as model.py used it, runs the payload; both markers go off."""
    with pytest.raises(AssertionError, match="Python ran"):
        with nothing_runs(marker):
            old_to_expr("x + 1", NAMES)
    _EVENTS.clear()
    with pytest.raises(AssertionError):
        with nothing_runs(marker):
            old_to_expr(f"x + (open('{M}', 'w').close() or 0)", NAMES)
    assert marker.exists()


# ---------------------------------------------------------------------- messages and the language
def test_message_names_construct_and_column():
    with pytest.raises(ModelFileError) as err:
        parse_expression("mu*x - y + __import__('os').system('touch PWNED') * 0", NAMES, where="m.toml: equation for x'")
    msg = str(err.value)
    assert msg.startswith("m.toml: equation for x': not allowed in an expression: the name '__import__'")
    assert "(column 12)" in msg and "attribute access '.system' (column 28)" in msg


def test_unknown_names_keep_the_model_error_class():
    with pytest.raises(UnknownNameError, match=r"uses 'k' \(column 2\), which is neither a state nor a parameter"):
        parse_expression("-k*x", NAMES)
    err = pytest.raises(UnknownNameError, parse_expression, "foo(x)", NAMES).value
    assert isinstance(err, ModelFileError) and isinstance(err, UnknownSymbolError) and "'foo'" in str(err)


@pytest.mark.parametrize("text, expected", [
    ("0.15*x", sp.Float("0.15") * X),
    ("2j*x", 2 * sp.I * X),
    ("abs(x) + max(x, 1) + min(x, y)", sp.Abs(X) + sp.Max(X, 1) + sp.Min(X, Y)),
    ("Piecewise((x, (x > 0) & (y <= 1)), (-x, True))", sp.Piecewise((X, (X > 0) & (Y <= 1)), (-X, True))),
    ("E**x - exp(x) + pi + Rational(1, 3)", sp.pi + sp.Rational(1, 3)),
    ("atan2(y, x) + log(x, 10)", sp.atan2(Y, X) + sp.log(X, 10)),
])
def test_language_features(text, expected):
    assert parse_expression(text, NAMES) == expected


def test_model_names_take_precedence_over_constants():
    E, I = sp.Symbol("E", real=True), sp.Symbol("I", real=True)
    assert parse_expression("E*I", {"E": E, "I": I}) == E * I
    with pytest.raises(ModelFileError, match="a name of the model, not a function"):
        parse_expression("sign(x)", {"sign": sp.Symbol("sign"), "x": X})


def test_parameter_values(tmp_path):
    assert parse_number("0.15") == sp.Rational(3, 20) and parse_number(" -3 / 4 ") == sp.Rational(-3, 4)
    assert parse_number("007") == 7 and parse_number("1e-3") == sp.Rational(1, 1000)
    assert parse_number("sqrt(2)/2") == sp.sqrt(2) / 2
    with pytest.raises(ModelError, match="real number"):
        load_model(_model(tmp_path, value='"1 + I"'))
    with pytest.raises(ModelFileError, match="not a finite number"):
        parse_number("1/0")


def test_non_string_values_are_never_parsed_as_text(tmp_path, marker):
    """sympify of a list parses the strings inside it; values must be numbers, not containers."""
    path = _model(tmp_path, value="[" + _toml_str(f"open('{M}', 'w')") + "]")
    with nothing_runs(marker), pytest.raises(ModelError, match="is not a number"):
        load_model(path)


def test_docstring_examples_run():
    assert doctest.testmod(expressions, optionflags=doctest.ELLIPSIS).failed == 0


def test_trust_is_documented():
    readme = (ROOT / "README.md").read_text()
    assert "executed" in load_model.__doc__ and "trust" in load_model.__doc__
    assert re.search(r"\.py.*model file.*executed", readme, re.S) and "TOML" in readme and "safe" in readme


# ---------------------------------------------------------------------- limits
def test_limits_are_bounds_not_guesses():
    """Just inside each limit parses; just outside is a clear error (so the checks can fail)."""
    assert parse_expression(f"x**{MAX_EXPONENT}", NAMES) == X**MAX_EXPONENT
    with pytest.raises(ModelFileError, match="exponent"):
        parse_expression(f"x**{MAX_EXPONENT + 1}", NAMES)
    inside = "sin(" * (MAX_DEPTH - 1) + "x" + ")" * (MAX_DEPTH - 1)
    assert parse_expression(inside, NAMES).count(sp.sin) == MAX_DEPTH - 1
    with pytest.raises(ModelFileError, match="nested"):
        parse_expression("sin(" + inside + ")", NAMES)
    assert parse_expression("+".join(["x"] * 500), NAMES) == 500 * X  # a flat sum is one level
    assert parse_expression("2**1000 + (10**499)**2", NAMES) == 2**1000 + 10**998
    with pytest.raises(ModelFileError, match="digits"):
        parse_expression("(10**600)**2", NAMES)
    with pytest.raises(ModelFileError, match="exceeds the limit"):
        parse_expression("(10**600)*(10**600)", NAMES)
    choices = ", ".join(f"{i}*x - y" for i in range(MAX_CHOICES - 2))
    assert parse_expression(f"Piecewise((Max({choices}), x > 0), (0, True))", NAMES).has(sp.Max)
    with pytest.raises(ModelFileError, match="Max, Min and Piecewise"):
        parse_expression(f"Piecewise((Max({choices}, y), x > 0), (0, True))", NAMES)


# ---------------------------------------------------------------------- same results as the old parser
def _strings_of_the_suite():
    """Every string literal of the tests, models, notebooks and benchmarks, and every string value of TOML in them."""
    out = set()
    files = [f for d in ("tests", "models", "notebooks", "benchmarks") for f in sorted((ROOT / d).glob("*.py"))]
    for f in files:
        if f.name == "test_expressions.py":  # hostile strings: never hand them to the old parser
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                out.add(node.value)
    tomls = [f.read_text() for f in MODELS.glob("*.toml")] + [s for s in out if "[equations]" in s]
    for text in tomls:
        with contextlib.suppress(tomllib.TOMLDecodeError):
            out |= set(_toml_strings(tomllib.loads(text)))
    return out


def _toml_strings(d):
    for v in d.values():
        if isinstance(v, dict):
            yield from _toml_strings(v)
        elif isinstance(v, str):
            yield v
        elif isinstance(v, list):
            yield from (x for x in v if isinstance(x, str))


_ARITHMETIC = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call, ast.Name, ast.Constant, ast.Tuple, ast.Compare,
               ast.Load, ast.operator, ast.unaryop, ast.cmpop)


def _arithmetic(text):
    """Only arithmetic-shaped strings go to the old parser (it evaluates them): no attributes, strings, ..."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError):
        return None
    nodes = list(ast.walk(tree))
    if not all(isinstance(n, _ARITHMETIC) for n in nodes) or any(
            isinstance(n, ast.Constant) and not isinstance(n.value, (int, float, complex)) for n in nodes):
        return None
    for n in nodes:  # no power towers or big exponents: the old parser would compute 10**10**10 for hours
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Pow) and any(
                isinstance(m, ast.BinOp) and isinstance(m.op, ast.Pow)
                or isinstance(m, ast.Constant) and abs(m.value) > 100 for m in ast.walk(n.right)):
            return None
    return tree


def _model_names(tree):
    """The names a model using this expression would declare: every plain name not called and not the language's."""
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id: sp.Symbol(n.id, real=True) for n in ast.walk(tree) if isinstance(n, ast.Name)
            and id(n) not in called and n.id not in FUNCTIONS and n.id not in CONSTANTS}


def test_every_expression_of_the_suite_parses_as_before():
    strings = _strings_of_the_suite()
    compared = refused = 0
    for text in sorted(strings):
        tree = _arithmetic(text)
        if tree is None:
            continue
        names = _model_names(tree)
        try:
            new, why = _to_expr(text, names, "test"), ""
        except ModelFileError as exc:
            new, why = None, str(exc)
        if "limit" in why:  # e.g. "10**10**10" in a benchmark: the old parser would compute it for hours
            refused += 1
            continue
        try:
            old = old_to_expr(text, names)
        except Exception:
            old = None
        if old is None or old_rejects(old):
            refused += 1
            assert new is None or old_rejects(new), f"{text!r}: the old parser refused it, the new accepts {new!r}"
            continue
        if new is None and re.search(r"the operator '(%|//)'|names beginning with '__'|not a function of the", why):
            refused += 1  # outside the language on purpose: Mod, floor division, dunders, other SymPy functions
            continue
        assert new is not None, f"{text!r}: the old parser gave {old!r}, the new refuses it: {why}"
        assert sp.srepr(new) == sp.srepr(old), f"{text!r}: {sp.srepr(new)} != {sp.srepr(old)}"
        compared += 1
    assert compared >= 300 and refused >= 10  # the collection found the suite's expressions (and its prose)
    for needed in ("(mu - x**2)*v - x", "A - (B + 1)*x + x**2*y", "r*(2 - r)*x - y - (x**2 + y**2)*x",
                   "-x + Abs(x)**3", "e*q1**3"):
        assert needed in strings


def test_every_value_of_the_suite_parses_as_before():
    strings = _strings_of_the_suite()
    plain = {s for s in strings if re.fullmatch(r"\s*[-+0-9./eE ]+\s*", s)}
    compared = 0
    for text in sorted(plain | {s for s in strings if _arithmetic(s) is not None}):
        try:
            parse_number(text)
        except ModelFileError as exc:
            if "limit" in str(exc):  # never hand the old parser what the limits refuse
                continue
        try:
            old = old_parse_value(text)
        except Exception:
            continue
        assert sp.srepr(parse_number(text)) == sp.srepr(old), text
        compared += 1
    assert compared >= 40 and "54.1223" in plain and "0.15" in plain


@pytest.mark.parametrize("path", sorted(MODELS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_toml_models_parse_as_before(path):
    data = tomllib.loads(path.read_text())
    model = load_model(path)
    symbols = {s.name: s for s in model.states + model.parameters}
    for state, expr in zip(model.state_names, model.rhs):
        assert sp.srepr(expr) == sp.srepr(old_to_expr(data["equations"][state], symbols))
    for k, v in data.get("parameters", {}).items():
        old = old_parse_value(v) if isinstance(v, str) else sp.sympify(v)
        assert sp.srepr(model.defaults[k]) == sp.srepr(old)


def test_shipped_python_model_defaults_parse_as_before():
    namespace = runpy.run_path(str(MODELS / "flutter_rig.py"))
    for k, v in namespace["defaults"].items():
        assert sp.srepr(namespace["model"].defaults[k]) == sp.srepr(old_parse_value(v))


# ---------------------------------------------------------------------- property: same as parse_expr
_LEAF = st.one_of(
    st.sampled_from(["x", "y", "mu", "pi", "E"]),
    st.integers(0, 60).map(str),
    st.sampled_from(["0.15", "2.5", "1e-3", "3.0e2", "0.333333333333333333333", "1_000", "7."]),
)
_UNARY = sorted({"exp", "log", "sin", "cos", "tan", "sinh", "cosh", "tanh", "sqrt", "atan", "asin", "acos", "erf",
                 "Abs", "abs", "sign", "cbrt"})


def _paren(s, p):
    return f"({s})" if p else s


def _extend(children):
    pair = st.tuples(children, children, st.booleans(), st.booleans())
    return st.one_of(
        st.tuples(pair, st.sampled_from(["+", "-", "*", "/"])).map(
            lambda t: f"{_paren(t[0][0], t[0][2])} {t[1]} {_paren(t[0][1], t[0][3])}"),
        st.tuples(children, st.sampled_from(["-3", "-1", "2", "3", "(1/2)", "x", "(-y)", "0.5"])).map(
            lambda t: f"({t[0]})**{t[1]}"),
        st.tuples(st.sampled_from(["-", "+"]), children).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(st.sampled_from(_UNARY), children).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(st.sampled_from(["atan2", "Max", "min", "log"]), children, children).map(
            lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        st.tuples(children, children).map(lambda t: f"Piecewise(({t[0]}, x > {t[1]}), (0, True))"),
    )


EXPRESSIONS = st.recursive(_LEAF, _extend, max_leaves=10)


@settings(max_examples=150, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(EXPRESSIONS)
def test_random_expressions_parse_as_parse_expr_does(text):
    """The raw parse equals parse_expr's, and model._to_expr equals the old _to_expr (srepr: same tree)."""
    try:
        old = old_parse(text, NAMES)
    except Exception:  # e.g. a comparison SymPy cannot decide: the new parser refuses it too
        with pytest.raises(ModelFileError):
            parse_expression(text, NAMES)
        return
    if _choice_arguments(text) > expressions.MAX_CHOICES:  # the documented resource limit, counted independently
        with pytest.raises(ModelFileError, match="Max, Min and Piecewise calls have more than"):
            parse_expression(text, NAMES)
        return
    assert sp.srepr(parse_expression(text, NAMES)) == sp.srepr(old)
    assert sp.srepr(_to_expr(text, NAMES, "test")) == sp.srepr(old_to_expr(text, NAMES))


def _choice_arguments(text: str) -> int:
    """Arguments of all Max/Min/Piecewise calls in ``text`` (and the Python aliases ``max``/``min``),
    counted with the standard ``ast`` module."""
    return sum(len(node.args) for node in ast.walk(ast.parse(text, mode="eval"))
               if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
               and node.func.id in ("Max", "Min", "max", "min", "Piecewise"))


def test_choice_limit_counter_sees_nested_piecewise():
    """The counter above against a hand count (negative control: under the limit it does not fire)."""
    nested = ("Piecewise((Piecewise((x, x > x), (0, True)), x > Piecewise(((Piecewise((7., x > 1_000), (0, True)))"
              " + (Piecewise((7., x > 1_000), (0, True))), x > 46), (0, True))), (0, True))")
    assert _choice_arguments(nested) == 10 > expressions.MAX_CHOICES
    with pytest.raises(ModelFileError, match="more than 8 arguments"):
        parse_expression(nested, NAMES)
    assert _choice_arguments("Max(x, 1) + Min(x, 2)") == 4
    # the lowercase aliases count too (the case hypothesis found: 10 arguments, two of them in min)
    aliased = "Max(Max(x, x), Piecewise((Max(x, x), x > min(x, x)), (0, True)))"
    assert _choice_arguments(aliased) == 10
    with pytest.raises(ModelFileError, match="more than 8 arguments"):
        parse_expression(aliased, NAMES)
