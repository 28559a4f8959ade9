"""What every subcommand of the command line shares: checks before computing, safe writing.

The error contract of ``normalform`` (see :mod:`normalform.cli`): a user error prints one
line ``normalform: error: ...`` and exits with status 2; an internal error exits with status
1 and a hint to rerun with ``--debug``; a traceback appears only with ``--debug``.  To keep
that promise without computing for minutes first, every subcommand calls
:func:`check_arguments` on its parsed arguments before any computation: output paths
(``--output``/``-o``, ``--plot``), ``NAME=VALUE`` assignments (``--set``), intervals and
non-finite numbers are validated there, with messages that name the command-line flag.
Outputs are then written by :func:`write_text` / :func:`save_figure`, which never leave a
partial file behind (they write a temporary file next to the target and rename it).

A subcommand added later gets the same checks by naming its options ``output``, ``plot``,
``set`` (argparse ``dest``) and calling :func:`check_arguments` first.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

from ..errors import MissingDependencyError, OptionError, OutputPathError
from ..model._expressions import parse_assignment
from ..errors import ParameterError, StateError

__all__ = [
    "check_arguments",
    "check_output",
    "check_plot",
    "check_assignments",
    "parameter_assignments",
    "check_model_options",
    "check_state",
    "flag",
    "write_text",
    "save_figure",
]

PLOTS_EXTRA = 'pip install "normalform[plots]"'


def flag(dest: str) -> str:
    """The command-line spelling of an argparse ``dest``: ``hopf_bracket`` -> ``--hopf-bracket``."""
    return "--" + dest.replace("_", "-")


# ---------------------------------------------------------------------- output paths
def check_output(path: str | os.PathLike | None, option: str = "--output", *,
                 inputs: Iterable[str | os.PathLike | None] = ()) -> Path | None:
    """Check that ``path`` can be written, without creating it.

    Raises :class:`~normalform.errors.OutputPathError` if the path is a directory, its
    directory does not exist or is not writable, an existing file is not writable, a
    device refuses writes (``/dev/full``), or the path is one of the ``inputs``.
    """
    if path is None:
        return None
    text = str(path)
    if not text.strip():
        raise OutputPathError(f"{option} needs a file name.")
    p = Path(text)
    if p.is_dir():
        raise OutputPathError(f"{option} {text}: is a directory; give a file name (e.g. {option} "
                              f"{os.path.join(text, 'out' + _example_suffix(option))}).")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise OutputPathError(f"{option} {text}: the directory {str(parent)!r} does not exist; create it first "
                              f"(mkdir -p {parent}) or choose another path.")
    if not parent.is_dir():
        raise OutputPathError(f"{option} {text}: {str(parent)!r} is not a directory.")
    for src in inputs:
        if src is not None and p.exists() and Path(src).exists() and os.path.samefile(p, src):
            raise OutputPathError(f"{option} {text} would overwrite the input file {str(src)!r}; choose another path.")
    if p.exists():
        if not os.access(p, os.W_OK):
            raise OutputPathError(f"{option} {text}: permission denied (the file is not writable).")
        if not p.is_file():  # a device or a pipe: probe with an empty write (fails on /dev/full)
            try:
                fd = os.open(p, os.O_WRONLY | os.O_NONBLOCK)
                try:
                    os.write(fd, b"")
                finally:
                    os.close(fd)
            except OSError as exc:
                raise OutputPathError(f"{option} {text}: cannot write there ({exc.strerror}).") from None
    elif not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {text}: permission denied (the directory {str(parent)!r} is not writable).")
    if not p.exists() or p.is_file():
        # The file is written through a temporary file beside it (see _write_bytes): probe exactly that,
        # which also catches what os.access cannot see (root on a read-only directory, a read-only mount).
        try:
            fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=str(parent))
        except OSError as exc:
            raise OutputPathError(f"{option} {text}: cannot write in {str(parent)!r} "
                                  f"({(exc.strerror or str(exc)).lower()}); choose another path.") from None
        os.close(fd)
        os.unlink(probe)
    return p


def _example_suffix(option: str) -> str:
    return ".png" if "plot" in option else ".txt"


def _supported_figure_formats() -> list[str]:
    from matplotlib.figure import Figure

    return sorted(Figure().canvas.get_supported_filetypes())


def check_plot(path: str | os.PathLike | None, option: str = "--plot", *,
               inputs: Iterable[str | os.PathLike | None] = ()) -> Path | None:
    """Check a figure path: matplotlib installed, a format it writes, a writable location."""
    if path is None:
        return None
    try:
        import matplotlib
    except ImportError:
        raise MissingDependencyError(f"{option} needs matplotlib, which is not installed: {PLOTS_EXTRA}") from None
    matplotlib.use("Agg")  # never open a window from the command line
    suffix = Path(str(path)).suffix.lower().lstrip(".")
    formats = _supported_figure_formats()
    if suffix not in formats:
        what = f"'.{suffix}' is not a figure format" if suffix else "has no suffix"
        raise OptionError(f"{option} {path}: {what}; use one of {', '.join('.' + f for f in formats)} "
                          f"(e.g. {option} branch.png).")
    return check_output(path, option, inputs=inputs)


# ---------------------------------------------------------------------- other options
def check_assignments(items: Sequence[str] | None, option: str = "--set") -> dict[str, str]:
    """``NAME=VALUE`` items: a valid name and a finite number each, parsed as data (never evaluated).

    Returns ``{name: value string}``; the subcommand's own parsing then applies them.  A value
    the expression parser refuses keeps the parser's message (it names the offending construct).
    """
    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise OptionError(f"{option} expects NAME=VALUE (e.g. {option} k_a=54.11), got {item!r}.")
        name, value = (s.strip() for s in item.split("=", 1))
        if not value:
            raise OptionError(f"{option} {item}: no value after '='.")
        _, v = parse_assignment(item, option=option)
        try:
            ok = math.isfinite(float(v))
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise OptionError(f"{option} {item}: {value!r} is not a finite number (give e.g. {option} {name}=1.5).")
        out[name] = value
    return out


def parameter_assignments(items: Sequence[str] | None, option: str = "--set") -> dict[str, Any]:
    """The ``--set NAME=VALUE`` items of every subcommand, as exact values (one parser, one meaning).

    Checked by :func:`check_assignments`; each value is the exact number written
    (``k_a=54.1223`` gives the rational ``541223/10000``; the numeric analyses convert it to
    the nearest float, the symbolic ones keep it exact).
    """
    check_assignments(items, option)
    return dict(parse_assignment(item, option=option) for item in items or [])


def _finite(dest: str, value: Any) -> None:
    vals = value if isinstance(value, (list, tuple)) else [value]
    for v in vals:
        if isinstance(v, float) and not math.isfinite(v):
            raise OptionError(f"{flag(dest)} must be a finite number, got {v}.")


def _interval(dest: str, value: Any) -> None:
    if value is None:
        return
    lo, hi = value
    if not lo < hi:
        raise OptionError(f"{flag(dest)} LO HI needs LO < HI, got {lo:g} {hi:g}.")


INTERVAL_OPTIONS = ("bracket", "hopf_bracket", "window")
OUTPUT_OPTIONS = ("output",)
PLOT_OPTIONS = ("plot",)
INPUT_OPTIONS = ("model", "free_decay", "records", "lco")


def check_arguments(args: Any) -> None:
    """The checks every subcommand runs on its parsed arguments before computing anything.

    Non-finite numbers, intervals (``--bracket``, ``--hopf-bracket``, ``--window``: LO < HI),
    ``--set NAME=VALUE`` items, the output file (``--output``) and the figure file
    (``--plot``: matplotlib installed, a known format, a writable place).
    """
    ns = vars(args)
    for dest, value in ns.items():
        if dest != "debug":
            _finite(dest, value)
    for dest in INTERVAL_OPTIONS:
        _interval(dest, ns.get(dest))
    if "set" in ns:
        check_assignments(ns.get("set"))
    inputs = [ns.get(k) for k in INPUT_OPTIONS if isinstance(ns.get(k), str)]
    outputs = [ns.get(k) for k in OUTPUT_OPTIONS + PLOT_OPTIONS if ns.get(k)]
    if len(outputs) != len(set(map(str, outputs))):
        raise OutputPathError(f"--output and --plot name the same file {outputs[0]!r}; give two different files.")
    for dest in OUTPUT_OPTIONS:
        check_output(ns.get(dest), flag(dest), inputs=inputs)
    for dest in PLOT_OPTIONS:
        check_plot(ns.get(dest), flag(dest), inputs=inputs)


def check_model_options(system, args, *, where: Sequence[str] = ("bracket",)) -> None:
    """Checks that need the model (loaded, not yet analysed): ``--parameter``, ``--set`` names,
    ``--symbolic`` names, and that a bifurcation parameter and where to look for the Hopf point
    are known (``where``: the options that say it, e.g. ``("bracket",)`` or ``("hopf_bracket", "hopf")``)."""
    ns = vars(args)
    par = ns.get("parameter")
    if par is not None and par not in system.parameter_names:
        raise ParameterError(str(system._unknown_parameter(par, "--parameter")))
    if par is None and system.hopf is None:
        raise OptionError(f"model {system.name!r} names no bifurcation parameter: give --parameter NAME (one of "
                          f"{list(system.parameter_names)}), or add a [hopf] table to the model file.")
    given = any(ns.get(k) is not None for k in where)
    first = flag(where[0]) + " LO HI" if where else "--bracket LO HI"
    if not given and system.hopf is None:
        raise OptionError(f"model {system.name!r} says nowhere to look for the Hopf point: give {first} "
                          "(or a [hopf] table with a bracket in the model file).")
    if not given and par is not None and system.hopf is not None and par != system.hopf.parameter:
        raise OptionError(f"--parameter {par}: the model's [hopf] table is for {system.hopf.parameter!r}; "
                          f"give {first} for {par!r}.")
    for name in check_assignments(ns.get("set")):
        if name not in system.parameter_names:
            raise ParameterError(str(system._unknown_parameter(name, "--set")))
    sym = ns.get("symbolic")
    if sym:
        bif = par or (system.hopf.parameter if system.hopf else None)
        for name in (s.strip() for s in sym.split(",")):
            if not name:
                raise OptionError(f"--symbolic {sym}: give comma-separated parameter names, e.g. --symbolic k_a2,k_a3.")
            if name not in system.parameter_names:
                raise ParameterError(str(system._unknown_parameter(name, "--symbolic")))
            if name == bif:
                raise OptionError(f"--symbolic {name}: {name!r} is the bifurcation parameter (it enters as "
                                  f"mu = {name} - {name}_c) and cannot also be kept symbolic.")


def check_state(system, state: str | None, option: str = "--state") -> None:
    """``state`` must be a state of the model."""
    if state is not None and state not in system.state_names:
        raise StateError(f"{option} {state}: not a state of model {system.name!r}; its states are "
                         f"{list(system.state_names)}.")


# ---------------------------------------------------------------------- writing
def _write_bytes(path: str | os.PathLike, data: bytes, option: str) -> None:
    p = Path(str(path))
    try:
        if p.exists() and not p.is_file():  # a device or a pipe: write in place
            with open(p, "wb") as fh:
                fh.write(data)
            return
        mode = (p.stat().st_mode & 0o777) if p.exists() else (0o666 & ~_umask())
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=str(p.parent) if str(p.parent) else ".")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, mode)
            os.replace(tmp, p)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError as exc:
        raise OutputPathError(f"{option} {path}: cannot write ({exc.strerror or exc}); nothing was written.") from None


def _umask() -> int:
    old = os.umask(0)
    os.umask(old)
    return old


def write_text(path: str | os.PathLike, text: str, option: str = "--output") -> None:
    """Write ``text`` (a final newline added) to ``path`` completely, or not at all."""
    _write_bytes(path, (text if text.endswith("\n") else text + "\n").encode(), option)


def save_figure(fig, path: str | os.PathLike, option: str = "--plot", **savefig_kwargs) -> None:
    """Save a matplotlib figure to ``path`` (format from the suffix) completely, or not at all."""
    buf = io.BytesIO()
    fmt = Path(str(path)).suffix.lower().lstrip(".")
    fig.savefig(buf, format=fmt, **savefig_kwargs)
    _write_bytes(path, buf.getvalue(), option)
