"""The command line's error contract, on a table of bad invocations.

For every row: the exit status (2 for a user error, 1 for an internal error), exactly one
line on stderr starting ``normalform: error:`` (or ``normalform: internal error:``), the
expected words in it, no traceback, and no output file left behind -- except a partial
continuation branch, which must say that it is partial.  Most rows run in-process through
``normalform.cli.main`` (fast); a few run ``python -m normalform`` in a subprocess, where the
traceback and the exit status are those a user sees.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from normalform import datasets
from normalform.cli import main

from conftest import MODELS, ROOT

RIG = str(MODELS / "flutter_rig.py")
VDP = str(MODELS / "van_der_pol.toml")
BRUSS = str(MODELS / "brusselator.toml")
WANG = str(MODELS / "wang_airfoil.py")
FREE_DECAY = str(datasets.path("flutter_rig", "free_decay_model1.csv"))
LCOS = str(datasets.path("flutter_rig", "lco_unstable_model1.csv"))

OSC = '''\
name = "osc"
states = ["x", "y"]
[parameters]
r = 0.0
[equations]
x = "r*x - y - {nl}"
y = "x + r*y"
'''
HOPF = '[hopf]\nparameter = "r"\nbracket = {bracket}\n'

# files created in the working directory of every case (a fresh tmp_path)
FILES = {
    "unknown_function.toml": OSC.format(nl="foo(x)") + HOPF.format(bracket="[-1.0, 1.0]"),
    "huge_number.toml": OSC.format(nl="1e200**2*x**3") + HOPF.format(bracket="[-1.0, 1.0]"),
    "bracket_text.toml": OSC.format(nl="x**3") + HOPF.format(bracket='"-1 to 1"'),
    "no_hopf.toml": OSC.format(nl="x**3"),
    "syntax.toml": 'name = "x"\nstates = [\n',
    "no_states.toml": '[equations]\nx = "-x"\n',
    "unknown_key.toml": 'states = ["x"]\ncolour = "red"\n[equations]\nx = "-x"\n',
    "number_equation.toml": 'states = ["x"]\n[equations]\nx = 3\n',
    "undeclared.toml": 'states = ["x"]\n[equations]\nx = "-k*x"\n',
    "unparsable.toml": 'states = ["x"]\n[equations]\nx = "-x*("\n',
    "missing_equation.toml": 'states = ["x", "y"]\n[equations]\nx = "-y"\n',
    "double_hopf.toml": '''\
name = "double_hopf"
states = ["x1", "x2", "x3", "x4"]
[parameters]
mu = 0.0
[equations]
x1 = "mu*x1 - x2 - x1*(x1**2 + x2**2)"
x2 = "x1 + mu*x2 - x2*(x1**2 + x2**2)"
x3 = "mu*x3 - 2*x4 - x3*(x3**2 + x4**2) + x1**2"
x4 = "2*x3 + mu*x4 - x4*(x3**2 + x4**2)"
[hopf]
parameter = "mu"
bracket = [-0.5, 0.5]
''',
    "raises.py": "raise RuntimeError('boom')\n",
    "no_model.py": "x = 1\n",
    "model.txt": "states = x\n",
    "lco_above.csv": "wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz\n18.5,0.010,2.4\n19.0,0.012,2.4\n20.0,0.015,2.4\n",
    "lco_mm.csv": "wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz\n14.9,15.8,2.45\n15.7,11.7,2.47\n16.5,10.9,2.45\n",
    "lco_text.csv": "wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz\n14.9,0.0158,2.45\n15.7,abc,2.47\n16.5,0.0109,2.45\n",
    "lco_no_column.csv": "speed,amp\n14.9,0.0158\n15.7,0.0117\n",
    "free_decay_no_pitch.csv": "t_s,heave_m\n0,0.01\n0.01,0.009\n",
    "empty.csv": "",
}

# (id, argv, exit status, words the one-line message must contain)
CASES = [
    # --- report: options checked before anything is computed
    ("order-2", ["report", RIG, "--order", "2"], 2, ["--order 2", "order 3"]),
    ("order-negative", ["report", RIG, "--order", "-1"], 2, ["--order"]),
    ("samples-0", ["report", RIG, "--samples", "0"], 2, ["--samples 0"]),
    ("samples-not-int", ["report", RIG, "--samples", "abc"], 2, ["--samples", "invalid int"]),
    ("format-pdf", ["report", RIG, "--format", "pdf"], 2, ["--format", "invalid choice"]),
    ("no-model-argument", ["report"], 2, ["model"]),
    ("unknown-command", ["curvy", RIG], 2, ["invalid choice"]),
    ("model-missing", ["report", "nosuch.py"], 2, ["does not exist"]),
    ("model-suffix", ["report", "model.txt"], 2, [".py", ".toml"]),
    ("parameter-unknown", ["report", RIG, "--parameter", "speed"], 2, ["--parameter", "'speed'", "not a parameter"]),
    ("bracket-reversed", ["report", RIG, "--bracket", "10", "5"], 2, ["--bracket", "LO < HI"]),
    ("bracket-nan", ["report", RIG, "--bracket", "nan", "5"], 2, ["--bracket", "finite"]),
    ("bracket-no-hopf", ["report", RIG, "--bracket", "5", "10"], 2, ["no complex pair crosses"]),
    ("set-not-a-number", ["report", RIG, "--set", "k_a=abc"], 2, ["--set k_a: 'abc'", "a value is a number"]),
    ("set-no-equals", ["report", RIG, "--set", "k_a"], 2, ["--set expects NAME=VALUE"]),
    ("set-unknown-name", ["report", RIG, "--set", "k_x=1"], 2, ["--set", "'k_x'", "not a parameter"]),
    ("symbolic-bifurcation-parameter", ["report", RIG, "--symbolic", "U"], 2, ["--symbolic U", "bifurcation"]),
    ("symbolic-unknown", ["report", RIG, "--symbolic", "k_a9"], 2, ["--symbolic", "'k_a9'"]),
    ("order-0-with-symbolic", ["report", RIG, "--order", "0", "--symbolic", "k_a2"], 2, ["--order 0"]),
    # --- report: output paths, all refused before computing
    ("output-no-directory", ["report", RIG, "-o", "nodir/x.md"], 2, ["--output nodir/x.md", "does not exist"]),
    ("output-is-directory", ["report", RIG, "-o", "."], 2, ["--output .", "directory"]),
    ("output-dev-full", ["report", RIG, "-o", "/dev/full"], 2, ["--output /dev/full", "No space"]),
    ("output-parent-is-file", ["report", RIG, "-o", "model.txt/x.md"], 2, ["not a directory"]),
    ("output-overwrites-model", ["report", "double_hopf.toml", "-o", "double_hopf.toml"], 2, ["overwrite the input"]),
    # --- report: results that were asked for and not computed
    ("double-hopf", ["report", "double_hopf.toml"], 2, ["normal form was not computed", "double Hopf"]),
    ("symbolic-moves-equilibrium", ["report", BRUSS, "--symbolic", "A"], 2,
     ["not computed", "'A'", "move the equilibrium", "numeric"]),
    ("defective-with-order", ["report", WANG, "--order", "5"], 2, ["does not apply", "non-semi-simple"]),
    # --- model files (messages in the terms of the file and the command line)
    ("unknown-function", ["report", "unknown_function.toml"], 2, ["'foo'", "not a function of the expression language"]),
    ("huge-number", ["report", "huge_number.toml"], 2, ["double precision"]),
    ("bracket-as-text", ["report", "bracket_text.toml"], 2, ["bracket must be [lo, hi]", "-1 to 1"]),
    ("no-hopf-table", ["report", "no_hopf.toml"], 2, ["--parameter"]),
    ("no-hopf-table-no-bracket", ["report", "no_hopf.toml", "--parameter", "r"], 2, ["--bracket LO HI"]),
    ("toml-syntax", ["report", "syntax.toml"], 2, ["not valid TOML"]),
    ("toml-no-states", ["report", "no_states.toml"], 2, ["'states'"]),
    ("toml-unknown-key", ["report", "unknown_key.toml"], 2, ["unknown key", "colour"]),
    ("toml-number-equation", ["report", "number_equation.toml"], 2, ["string expression"]),
    ("toml-undeclared-symbol", ["report", "undeclared.toml"], 2, ["'k'", "[parameters]"]),
    ("toml-unparsable", ["report", "unparsable.toml"], 2, ["cannot parse"]),
    ("toml-missing-equation", ["report", "missing_equation.toml"], 2, ["no equation", "y"]),
    ("py-raises", ["report", "raises.py"], 2, ["RuntimeError", "boom"]),
    ("py-no-model", ["report", "no_model.py"], 2, ["`model"]),
    # --- continue
    ("continue-plot-format", ["continue", VDP, "--to", "1", "--plot", "b.xyz"], 2, ["--plot b.xyz", ".png"]),
    ("continue-plot-no-suffix", ["continue", VDP, "--to", "1", "--plot", "b"], 2, ["--plot b", "no suffix"]),
    ("continue-plot-no-directory", ["continue", VDP, "--to", "1", "--plot", "nodir/b.png"], 2,
     ["--plot nodir/b.png", "does not exist"]),
    ("continue-output-directory", ["continue", VDP, "--to", "1", "-o", "."], 2, ["--output .", "directory"]),
    ("continue-output-dev-full", ["continue", VDP, "--to", "1", "-o", "/dev/full"], 2, ["/dev/full"]),
    ("continue-plot-same-as-output", ["continue", VDP, "--to", "1", "-o", "b.png", "--plot", "b.png"], 2,
     ["same file"]),
    ("continue-state", ["continue", VDP, "--to", "1", "--state", "zz"], 2, ["--state zz", "'x'"]),
    ("continue-ntst", ["continue", VDP, "--to", "1", "--ntst", "1"], 2, ["--ntst 1"]),
    ("continue-ds", ["continue", VDP, "--to", "1", "--ds", "0"], 2, ["--ds 0", "positive"]),
    ("continue-to-inf", ["continue", VDP, "--to", "inf"], 2, ["--to", "finite"]),
    ("continue-set", ["continue", VDP, "--to", "1", "--set", "mu=x"], 2, ["--set mu: 'x'", "a value is a number"]),
    ("continue-not-a-hopf-point", ["continue", VDP, "--to", "1", "--hopf", "0.5"], 2, ["not a Hopf point"]),
    ("continue-no-hopf-table", ["continue", "no_hopf.toml", "--to", "1"], 2, ["--parameter"]),
    # --- identify
    ("identify-set-not-a-number", ["identify", "linear", RIG, FREE_DECAY, "--set", "k_a=abc"], 2,
     ["--set k_a: 'abc'", "a value is a number"]),
    ("identify-lco-above-flutter", ["identify", "nonlinear", RIG, "lco_above.csv"], 2,
     ["18.5", "flutter point", "no unstable LCO"]),
    ("identify-lco-in-mm", ["identify", "nonlinear", RIG, "lco_mm.csv"], 2, ["mm"]),
    ("identify-lco-not-a-number", ["identify", "nonlinear", RIG, "lco_text.csv"], 2, ["'abc'", "not a number"]),
    ("identify-lco-no-column", ["identify", "nonlinear", RIG, "lco_no_column.csv"], 2, ["no column"]),
    ("identify-lco-empty", ["identify", "nonlinear", RIG, "empty.csv"], 2, ["empty"]),
    ("identify-free-decay-missing", ["identify", "linear", RIG, "nosuch.csv"], 2, ["does not exist"]),
    ("identify-free-decay-no-pitch", ["identify", "linear", RIG, "free_decay_no_pitch.csv", "--all-rows"], 2,
     ["pitch_rad"]),
    ("identify-w-a", ["identify", "linear", RIG, FREE_DECAY, "--w-a", "-1"], 2, ["--w-a -1"]),
    ("identify-order", ["identify", "nonlinear", RIG, LCOS, "--order", "2"], 2, ["--order 2"]),
    ("identify-plot-needs-branch", ["identify", "nonlinear", RIG, LCOS, "--plot", "b.png"], 2, ["--branch"]),
    ("identify-output-no-directory", ["identify", "nonlinear", RIG, LCOS, "-o", "nodir/fit.json"], 2,
     ["nodir/fit.json"]),
    ("identify-no-step", ["identify"], 2, ["STEP", "normalform identify --help"]),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def check_one_line(err: str, code: int) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    assert "Traceback" not in err
    prefix = "normalform: error: " if code == 2 else "normalform: internal error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def test_the_table_is_large_enough():
    assert len(CASES) >= 40 and len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("name, argv, status, words", CASES, ids=[c[0] for c in CASES])
def test_bad_invocation(name, argv, status, words, workdir, capsys):
    before = _files(workdir)
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == status, err
    line = check_one_line(err, code)
    for w in words:
        assert w in line, f"{w!r} not in {line!r}"
    for api_only in ("parameter=", "symbolic=None", "closure=False", "hopf_points(", "degenerate: degenerate"):
        assert api_only not in line  # messages in command-line terms
    assert _files(workdir) == before, "an output file was left behind"
    if name in ("double-hopf", "symbolic-moves-equilibrium", "defective-with-order"):
        assert "not computed" in out or "not applicable" in out  # the report says why, too
    else:
        assert out == ""


def test_plot_without_matplotlib(workdir, capsys, monkeypatch):
    """--plot names the extra to install when matplotlib is missing (its import made to fail)."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    for argv in (["continue", VDP, "--to", "1", "--plot", "b.png"],
                 ["identify", "linear", RIG, FREE_DECAY, "--plot", "fit.png"]):
        code = main(argv)
        line = check_one_line(capsys.readouterr().err, code)
        assert code == 2 and "--plot needs matplotlib" in line and 'pip install "normalform[plots]"' in line
    assert _files(workdir) == set(FILES)


def test_partial_branch_is_written_and_says_so(workdir, capsys):
    """A continuation that stops early keeps what it computed: the file and the message say 'partial'."""
    code = main(["continue", VDP, "--to", "0.8", "--max-steps", "3", "-o", "part.json"])
    out, err = capsys.readouterr()
    assert code == 2
    assert "PARTIAL" in err.splitlines()[0]  # 'wrote part.json (... status max_steps - a PARTIAL branch)'
    last = [ln for ln in err.splitlines() if ln.startswith("normalform:")]
    assert len(last) == 1 and "partial branch" in last[0] and "part.json" in last[0] and "Traceback" not in err
    import json

    doc = json.loads((workdir / "part.json").read_text())
    assert doc["status"] == "max_steps" and len(doc["points"]) == 4
    assert _files(workdir) == set(FILES) | {"part.json"}


def test_defective_point_in_continue_is_one_line(workdir, capsys):
    """The shipped non-semi-simple model: one line, no traceback (the wording belongs to the continuation)."""
    code = main(["continue", WANG, "--to", "1.4"])
    assert code in (1, 2)
    check_one_line(capsys.readouterr().err, code)


def test_internal_error_exits_1_with_a_debug_hint(workdir, capsys, monkeypatch):
    import normalform.cli._report

    def broken(*args, **kwargs):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(normalform.cli._report, "build_report", broken)  # the handler's binding
    code = main(["report", VDP])
    line = check_one_line(capsys.readouterr().err, code)
    assert code == 1 and "ZeroDivisionError" in line and "--debug" in line
    with pytest.raises(ZeroDivisionError):
        main(["report", VDP, "--debug"])
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "report", VDP])


def test_unwritable_directory(workdir, capsys):
    if os.geteuid() != 0:
        ro = workdir / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        target = "ro/x.md"
    else:  # root may write in any ordinary directory; sysfs refuses new files even to root
        assert Path("/sys/kernel").is_dir(), "no unwritable directory for root on this machine"
        target = "/sys/kernel/x.md"
    code = main(["report", VDP, "-o", target])
    assert code == 2 and "permission denied" in check_one_line(capsys.readouterr().err, code)
    assert not Path(target).exists()


# ---------------------------------------------------------------------- as a user runs it
def _run(*argv, code=None):
    cmd = [sys.executable, "-c", code, *argv] if code else [sys.executable, "-m", "normalform", *argv]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)


def test_subprocess_user_error_and_debug_traceback(tmp_path):
    res = _run("report", RIG, "--samples", "0")
    assert res.returncode == 2 and res.stdout == ""
    check_one_line(res.stderr, 2)
    res = _run("report", RIG, "-o", str(tmp_path / "nodir" / "x.md"))
    assert res.returncode == 2 and "does not exist" in check_one_line(res.stderr, 2)
    res = _run("report", RIG, "--samples", "0", "--debug")
    assert res.returncode == 1 and "Traceback" in res.stderr and "OptionError" in res.stderr


def test_subprocess_plot_without_matplotlib(tmp_path):
    block = ("import sys; sys.modules['matplotlib'] = None; from normalform.cli import main; "
             "sys.exit(main(sys.argv[1:]))")
    res = _run("continue", VDP, "--to", "1", "--plot", str(tmp_path / "b.png"), code=block)
    assert res.returncode == 2 and 'pip install "normalform[plots]"' in check_one_line(res.stderr, 2)
    assert not list(tmp_path.iterdir())
