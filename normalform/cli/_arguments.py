"""The argument parsers of every subcommand (argparse only: nothing mathematical is imported here).

:func:`normalform.cli.build_parser` assembles them; the handlers live in one private module per
subcommand group and are imported only when their subcommand runs.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..sweep._spec import QUANTITY_HELP

__all__ = ["EPILOG", "add_report_command", "add_continue_command", "add_report_arguments", "add_equilibria_arguments",
           "add_curve_command", "add_identify_command", "add_sweep_command"]

IDENTIFY_DESCRIPTION = "``normalform identify``: system identification from the rig's CSV measurements."


EPILOG = """\
model files:
  a Python file defining a module-level `model` (a normalform.System), or a TOML file:
    name = "stuart_landau"
    states = ["u1", "u2"]
    [parameters]          # name -> default value ("3/2" strings are exact)
    r = 0.0
    [equations]           # state -> expression of d(state)/dt (parsed as data, never run)
    u1 = "r*u1 - u2 - (u1**2 + u2**2)*u1"
    u2 = "r*u2 + u1 - (u1**2 + u2**2)*u2"
    [hopf]                # optional
    parameter = "r"
    bracket = [-1.0, 1.0] # or: guess = 0.0
  TOML files and option values are data: they are parsed, never executed. A .py model
  file is executed as Python: run only files you trust.
examples:
  normalform report models/flutter_rig.py
  normalform report models/brusselator.toml --format json --output bruss.json
  normalform report models/flutter_rig.py --set k_a=54.1223 --format tex
"""


CONTINUE_EXAMPLES = """\
examples:
  normalform continue models/flutter_rig.py --to 14 -o flutter_branch.csv --plot branch.png --state h
  normalform continue models/flutter_rig.py --window 14 20 --values 16.4 --progress
  normalform continue models/van_der_pol.toml --to 1 --values 0.1 0.5 --format json -o vdp.json
The run stops where the branch reaches either end of the parameter window (AUTO's RL0/RL1):
--to VALUE means the window between the Hopf value and VALUE, --window LO HI gives it.  A fold
of cycles inside the window is reported and passed (the subcritical rig: --to 14 goes down to
the fold at 14.68 m/s and back up to the flutter speed).  If the cycles are born on the other
side of the Hopf point the run stops at once with an error saying so.
The branch is written even if the run stops early (Newton failure, bracket left): the file
is then a partial branch (its "status" says why), the exit status is 2 and the error line
names the cause.
"""


EQUILIBRIA_EXAMPLES = """\
equilibria:
  normalform continue models/cstr.toml --equilibria --window 0.05 0.2 -o cstr.csv --plot cstr.png
  normalform continue models/lorenz.toml --equilibria --to 30 --format json
"""


CURVE_EXAMPLES = """\
examples:
  normalform curve hopf models/flutter_rig.py --second k_a --window 40 70 -o flutter_boundary.csv
  normalform curve hopf models/flutter_rig.py --second k_a3 --window 5000 12000 --order 5 --plot gh.png
  normalform curve hopf models/flutter_rig.py --second k_a3 --window 3000 12000 --fold-of-cycles --plot curves.png
  normalform curve fold-of-cycles models/flutter_rig.py --second k_a3 --to 12000 --format json -o lpc.json
  normalform curve fold-of-cycles models/flutter_rig.py --second k_a3 --to 3000 --start bautin \\
      --bautin-window 5000 12000 --plot lpc.png
The Hopf curve starts at the model's Hopf point (in --parameter, default the model's) and is
continued in (--parameter, --second) until --second reaches either end of its window (--to
VALUE: between its current value and VALUE; --window LO HI: followed both ways).  Along it:
omega and l1 (and l2 with --order 5) from the invariant normal-form formulas, Bautin (GH),
Bogdanov-Takens (BT, where the curve ends), zero-Hopf (ZH) and double-Hopf (HH) points.
The fold-of-cycles curve starts at the first fold of the cycles born at the Hopf point
(searched in --fold-window, default the model's Hopf bracket), or with --start bautin at the
first Bautin point of the Hopf curve in --bautin-window, from its normal form.
Output: CSV (default) or JSON {"curve", "parameters", "points", "special_points"}; --plot draws
the curves in the parameter plane (Hopf curve solid where supercritical, dashed where
subcritical; fold of cycles dash-dotted; special points marked).
"""


IDENTIFY_EXAMPLES = """\
examples:
  normalform identify run models/flutter_rig.py --free-decay normalform/datasets/flutter_rig/free_decay_model1.csv \\
      --lco normalform/datasets/flutter_rig/lco_unstable_model1.csv --predict-at 14.9,15.7,16.5,17.2 \\
      --output-model rig_identified.toml --format md
  normalform identify run rig_identified.toml --free-decay FD.csv --lco LCO.csv --configuration model2 \\
      --structure k_a2,k_a3,k_a5 --compare --plot branch.png -o run.json
  normalform identify linear models/flutter_rig.py normalform/datasets/flutter_rig/free_decay_model1.csv \\
      --parametrisation authors --w-a 17.718582566246432 --lco normalform/datasets/flutter_rig/lco_unstable_model1.csv
  normalform identify nonlinear models/flutter_rig.py normalform/datasets/flutter_rig/lco_unstable_model1.csv --order 3
  normalform identify nonlinear models/flutter_rig.py LCO.csv --forward continuation --branch -o fit.json
Column formats: free decay t_s, heave_m, pitch_rad[, in_id_segment][, rig_configuration]; LCOs wind_speed_m_s,
heave_amp_cbc_m, frequency_cbc_hz[, rig_configuration, branch] (SI units; other units are rejected).
"""


SWEEP_EXAMPLES = """\
examples:
  normalform sweep models/flutter_rig.py --over k_a2=0:1500:61 k_a3=-2000:8000:51 \\
      --quantities l1,criticality --plot criticality.png
  normalform sweep models/flutter_rig.py --over k_a=45:60:16 x_a=0.2:0.3:11 --quantities hopf,omega \\
      --output flutter_map --plot boundary.png --speed 17
  normalform sweep models/flutter_rig.py --samples tolerances.csv --quantities hopf,l1,fold \\
      --scheduler tcp://10.0.0.5:8786 --output margins --resume
  normalform sweep identified.toml --distribution identified.toml --n 200 --seed 1 --quantities hopf,l1,fold
cluster: without --scheduler a local Dask cluster (one worker process per core, --workers N) runs the
engine work; start a shared one with `dask scheduler` and `dask worker tcp://HOST:8786` (see README).
"""


def add_report_command(sub) -> Any:
    """Register ``report`` on an argparse subparsers object."""
    rep = sub.add_parser(
        "report",
        help="Hopf point, linear data and normal-form coefficients of a model",
        description="Locate the Hopf point of MODEL and print its coefficient report.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    rep.add_argument("model", help="model file (.py defining `model`, or .toml)")
    rep.add_argument("--format", choices=("md", "json", "tex"), default="md", help="output format (default md)")
    rep.add_argument("--output", "-o", help="write to FILE instead of standard output")
    rep.add_argument("--parameter", help="bifurcation parameter (default: the model's [hopf] parameter)")
    rep.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"), help="parameter interval to scan")
    rep.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    rep.add_argument("--samples", type=int, default=201, help="points of the coarse eigenvalue sweep (default 201)")
    rep.add_argument("--order", type=int, default=None,
                     help="order of the normal form (default 3; 5 gives l2, 7 gives l3; 0 skips it)")
    rep.add_argument("--symbolic", metavar="P1,P2",
                     help="parameters kept symbolic in the coefficients, e.g. k_a2,k_a3")
    rep.add_argument("--normal-form", choices=("classical", "simplest"), default="classical",
                     help="classical Hopf normal form (default), or also P. Yu's simplest normal form")
    add_report_arguments(rep)
    return rep


def add_continue_command(subparsers) -> Any:
    """Register ``continue`` on an argparse subparsers object."""
    p = subparsers.add_parser(
        "continue",
        help="continue periodic orbits (LCOs) from the Hopf point: branch, folds, stability",
        description="Continue the branch of periodic orbits born at the Hopf point of MODEL by orthogonal "
                    "collocation and pseudo-arclength continuation, until the parameter reaches either end of its "
                    "window.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=CONTINUE_EXAMPLES,
    )
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    p.add_argument("--to", type=float, metavar="VALUE",
                   help="continue in the window between the Hopf value and VALUE; stop at either end")
    p.add_argument("--window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="continue in the parameter window [LO, HI] (it must contain the Hopf value); "
                        "stop at either end")
    p.add_argument("--parameter", help="continuation parameter (default: the model's [hopf] parameter)")
    p.add_argument("--hopf", type=float, metavar="VALUE", help="start at the Hopf point near this parameter value")
    p.add_argument("--hopf-bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval in which to locate the Hopf point (default: the model's)")
    p.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="parameter region the branch must stay in (leaving it is an error; --window stops there "
                        "normally)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    p.add_argument("--values", nargs="+", type=float, default=(), metavar="V",
                   help="also locate and label the orbits at these parameter values (UZ)")
    p.add_argument("--ntst", type=int, default=40, help="mesh intervals (default 40)")
    p.add_argument("--ncol", type=int, default=4, help="collocation points per interval (default 4)")
    p.add_argument("--ds", type=float, default=0.02, help="initial arclength step (default 0.02)")
    p.add_argument("--ds-max", type=float, default=0.5, help="largest arclength step (default 0.5)")
    p.add_argument("--max-steps", type=int, default=400, help="step budget (default 400)")
    p.add_argument("--no-adapt", action="store_true", help="keep the uniform mesh (no mesh adaptation)")
    p.add_argument("--format", choices=("csv", "json"), help="output format (default: from the --output suffix, "
                                                                "else csv)")
    p.add_argument("--output", "-o", help="write the branch to FILE (default: standard output)")
    p.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram (png, pdf, svg)")
    p.add_argument("--state", help="state plotted (default: the first)")
    p.add_argument("--progress", action="store_true", help="print one line per point on stderr")
    add_equilibria_arguments(p)
    return p


def add_report_arguments(report_parser) -> None:
    """Add ``--continue-to VALUE`` to the ``report`` parser (the report then includes the fold)."""
    report_parser.add_argument("--continue-to", type=float, metavar="VALUE",
                               help="also continue the LCO branch in the window between the Hopf value and VALUE "
                                    "(stopping at either end) and report its folds")


def add_equilibria_arguments(parser) -> None:
    """Add ``--equilibria`` (and ``--window LO HI``, ``--guess``) to the ``continue`` parser."""
    g = parser.add_argument_group("equilibria (with --equilibria)")
    g.add_argument("--equilibria", action="store_true",
                   help="continue the branch of equilibria instead of periodic orbits: stability, folds (LP), "
                        "Hopf (H), Bogdanov-Takens (BT) and zero-Hopf (ZH) points; from the model's value of the "
                        "parameter to --to VALUE, or both ways across --window LO HI")
    try:
        g.add_argument("--window", nargs=2, type=float, metavar=("LO", "HI"),
                       help="parameter window: continue both ways until the branch leaves [LO, HI]")
    except argparse.ArgumentError:  # already added by the periodic-orbit options
        pass
    g.add_argument("--guess", action="append", metavar="STATE=VALUE",
                   help="equilibrium guess at the start (repeatable; default the model's [hopf] equilibrium "
                        "or the origin)")
    if parser.epilog and "--equilibria" not in parser.epilog:
        parser.epilog = parser.epilog + EQUILIBRIA_EXAMPLES


def add_curve_command(subparsers) -> Any:
    """Register ``curve`` (with the types ``hopf`` and ``fold-of-cycles``)."""
    p = subparsers.add_parser(
        "curve",
        help="two-parameter curves: Hopf (flutter) boundary with Bautin points, fold of cycles",
        description="Continue a curve of Hopf points or of folds of cycles in two parameters of MODEL.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=CURVE_EXAMPLES,
    )
    p.add_argument("type", choices=("hopf", "fold-of-cycles"), help="which curve")
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    p.add_argument("--second", required=True, metavar="P2", help="the second free parameter")
    end = p.add_mutually_exclusive_group(required=True)
    end.add_argument("--to", type=float, metavar="VALUE",
                     help="continue until P2 reaches VALUE (or the other end of the window: P2's start value)")
    end.add_argument("--window", nargs=2, type=float, metavar=("LO", "HI"),
                     help="continue in LO <= P2 <= HI, both ways from the start")
    p.add_argument("--parameter", help="the first parameter (default: the model's [hopf] parameter)")
    p.add_argument("--first-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="stop also where the first parameter leaves [LO, HI]")
    p.add_argument("--hopf", type=float, metavar="VALUE", help="start at the Hopf point near this value of the "
                                                               "first parameter")
    p.add_argument("--hopf-bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval of the first parameter in which to locate the Hopf point")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    p.add_argument("--values", nargs="+", type=float, default=(), metavar="V",
                   help="also label the points where P2 takes these values (UZ)")
    p.add_argument("--order", type=int, choices=(3, 5), default=3,
                   help="Hopf curve: 3 gives l1 along the curve, 5 also l2 (default 3; l2 is always given at GH)")
    p.add_argument("--fold-of-cycles", action="store_true",
                   help="Hopf curve: also continue the fold-of-cycles curve from each Bautin point found")
    p.add_argument("--start", choices=("fold", "bautin"), default="fold",
                   help="fold-of-cycles curve: start at a fold of the cycles from the Hopf point (default) or at a "
                        "Bautin point of the Hopf curve")
    p.add_argument("--fold-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="window of the first parameter in which the cycles are continued to find the fold "
                        "(default: the model's Hopf bracket)")
    p.add_argument("--bautin-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="window of P2 in which the Hopf curve is searched for a Bautin point (--start bautin)")
    p.add_argument("--ntst", type=int, default=40, help="fold of cycles: mesh intervals (default 40)")
    p.add_argument("--ncol", type=int, default=4, help="fold of cycles: collocation points per interval (default 4)")
    p.add_argument("--ds", type=float, help="initial step (scaled pseudo-arclength)")
    p.add_argument("--ds-max", type=float, help="largest step (scaled pseudo-arclength)")
    p.add_argument("--max-steps", type=int, help="step budget per direction")
    p.add_argument("--format", choices=("csv", "json"), help="output format (default: from the --output suffix, "
                                                                "else csv)")
    p.add_argument("--output", "-o", help="write the curve to FILE (default: standard output)")
    p.add_argument("--plot", metavar="FILE", help="save the curves in the parameter plane (png, pdf, svg)")
    p.add_argument("--progress", action="store_true", help="print one line per point on stderr")
    return p


def add_identify_command(subparsers) -> Any:
    """Register ``identify`` (sub-steps ``linear`` and ``nonlinear``) on an argparse subparsers object."""
    p = subparsers.add_parser("identify", help="identify the linear model from a free decay, or the nonlinear "
                                               "stiffness from measured LCOs (paper 001, Section 5)",
                              description=IDENTIFY_DESCRIPTION, epilog=IDENTIFY_EXAMPLES,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="identify_step", required=True, metavar="STEP")
    run = sub.add_parser("run", help="free decay -> linear model -> flutter calibration -> nonlinear fit -> branch",
                         description="End-to-end identification of a rig configuration (paper 001, Section 5).",
                         epilog=IDENTIFY_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("model", help="model file (.py defining `model`, or .toml, e.g. an identified model)")
    run.add_argument("--free-decay", required=True, metavar="FILE",
                     help="zero-wind free decay CSV (t_s, heave_m, pitch_rad[, in_id_segment])")
    run.add_argument("--lco", required=True, metavar="FILE", help="CBC LCO CSV (wind_speed_m_s, heave_amp_cbc_m, ...)")
    run.add_argument("--configuration", metavar="NAME", help="keep the rows with rig_configuration == NAME")
    run.add_argument("--branch", choices=("unstable",), help="LCO branch fitted (default: unstable rows when the file "
                                                             "has a branch column)")
    run.add_argument("--free", metavar="NAMES", help="identified linear parameters, e.g. k_a,c_a,k_h,c_h (default: "
                                                     "stiffness and damping of both degrees of freedom)")
    run.add_argument("--calibration", choices=("aero-factor", "wind-speed", "none", "auto"), default="aero-factor",
                     help="make the model's flutter speed agree with CBC's: an aerodynamic factor on rho (default), "
                          "the authors' wind-speed normalisation, none, or auto (the aero factor only when the two "
                          "differ by 2 sigma or more)")
    run.add_argument("--forward", choices=("continuation", "normal-form", "simplest"), default="continuation",
                     help="forward model of the nonlinear fit (the branch is always predicted by continuation)")
    run.add_argument("--order", type=int, default=5, help="normal-form order for --forward normal-form/simplest (5)")
    run.add_argument("--structure", metavar="NAMES", default="k_a2,k_a3",
                     help="fitted nonlinear coefficients (default k_a2,k_a3; candidates k_a5, k_h3, c_a3, ...)")
    run.add_argument("--compare", nargs="?", const="default", metavar="S1;S2",
                     help="compare structures (leave-one-out, AICc): ';'-separated lists, or the default set")
    run.add_argument("--predict-at", metavar="U1,U2,...", help="wind speeds (m/s) of the predicted branch")
    run.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                     help="Hopf bracket (default: the model's, widened until the flutter speed is found)")
    run.add_argument("--records", metavar="FILE", help="free_decay_records.csv (default: next to the free decay)")
    run.add_argument("--no-profile", action="store_true", help="skip the profile-likelihood intervals")
    run.add_argument("--output-model", metavar="FILE", help="write the identified model (TOML) to FILE")
    run.add_argument("--format", choices=("json", "md"), default="json")
    run.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram with the bands")
    run.add_argument("--output", "-o", help="write the result to FILE (default: stdout)")
    run.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    lin = sub.add_parser("linear", help="grey-box prediction-error fit of a zero-wind free decay (5.7)-(5.10)",
                         epilog=IDENTIFY_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    lin.add_argument("model")
    lin.add_argument("free_decay", help="free-decay CSV (t_s, heave_m, pitch_rad[, in_id_segment])")
    lin.add_argument("--records", help="free_decay_records.csv (default: next to the CSV, if present)")
    lin.add_argument("--all-rows", action="store_true", help="fit all rows (same as --segment all)")
    lin.add_argument("--parametrisation", choices=("free", "paper", "authors"), default="free",
                     help="free: the --free parameters and the full x0 (default: stiffness and damping of both "
                          "degrees of freedom); paper: I_a, c_a, c_h, h'(0), alpha'(0); authors: r_a, c_a, c_h, full x0")
    lin.add_argument("--free", metavar="NAMES", help="identified parameters for --parametrisation free, e.g. k_a,c_a")
    lin.add_argument("--w-a", type=float, help="measured pitch frequency (rad/s); k_a = I_a w_a^2 (paper, authors)")
    lin.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"), help="Hopf bracket (default: widened)")
    lin.add_argument("--segment", choices=("id", "auto", "all"), default="id",
                     help="in_id_segment rows (default), auto (those, or detected after the release), all rows")
    lin.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model default")
    lin.add_argument("--lco", help="also estimate the flutter speed/frequency from this LCO CSV (Fig. 8)")
    lin.add_argument("--plot", metavar="FILE", help="save the free-decay fit figure")
    lin.add_argument("--output", "-o", help="write the JSON result to FILE (default: stdout)")
    non = sub.add_parser("nonlinear", help="fit k_a2, k_a3 to unstable-LCO amplitudes (5.12)-(5.14)",
                         epilog=IDENTIFY_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    non.add_argument("model")
    non.add_argument("lco", help="LCO CSV (wind_speed_m_s, heave_amp_cbc_m, ...)")
    non.add_argument("--column", default="heave_amp_cbc_m", help="amplitude column (default heave_amp_cbc_m)")
    non.add_argument("--configuration", metavar="NAME", help="keep the rows with rig_configuration == NAME")
    non.add_argument("--lco-branch", choices=("unstable",), help="LCO branch filter (default: the unstable rows when "
                                                                 "the file has a branch column)")
    non.add_argument("--forward", choices=("normal_form", "simplest", "continuation"), default="normal_form")
    non.add_argument("--order", type=int, default=3, help="normal-form order (3, 5, ...)")
    non.add_argument("--k2-reference", type=float, help="k_a2 held here when only l1 is identifiable")
    non.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model default (e.g. start)")
    non.add_argument("--branch", action="store_true", help="continue the identified model: fold and stable branch")
    non.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram (needs --branch)")
    non.add_argument("--progress", action="store_true")
    non.add_argument("--output", "-o", help="write the JSON result to FILE (default: stdout)")
    return p


def add_sweep_command(subparsers) -> Any:
    """Register ``sweep`` on an argparse subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="Hopf/normal-form/fold quantities over parameter grids, samples or an identification's "
                      "uncertainty (Dask)",
        description="Compute flutter speed, Lyapunov coefficients, criticality and fold-of-cycles speed for many "
                    "parameter samples, locally or on a Dask cluster.",
        epilog=SWEEP_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    src = p.add_argument_group("samples (exactly one)")
    src.add_argument("--over", action="extend", nargs="+", metavar="NAME=LO:HI:N",
                     help="grid axis: N values from LO to HI (repeatable; the grid is the Cartesian product)")
    src.add_argument("--samples", metavar="FILE", help="CSV/Parquet file: one column per parameter, one row per sample")
    src.add_argument("--distribution", metavar="FILE",
                     help="identified model file ([identification] with covariance): sample its parameters")
    src.add_argument("--n", type=int, help="number of samples drawn with --distribution")
    src.add_argument("--seed", type=int, help="random seed of --distribution (default 0)")
    p.add_argument("--quantities", default="hopf,omega,l1,criticality",
                   help=f"comma-separated: {QUANTITY_HELP} (default hopf,omega,l1,criticality; "
                        "with --distribution hopf,l1,fold)")
    p.add_argument("--order", type=int, help="normal-form order (default: 3, or 5 when l2 is asked)")
    p.add_argument("--state", help="state of amplitude@U (default: the first state)")
    p.add_argument("--parameter", help="bifurcation parameter (default: the model's [hopf] parameter)")
    p.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval scanned for the Hopf point and confining the fold continuation")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: start a local cluster)")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--chunk-size", type=int, help="samples per task and per output file")
    p.add_argument("--continuation", action="append", metavar="NAME=VALUE",
                   help="a ContinuationSettings field of the fold continuation, e.g. ntst=20 (repeatable)")
    p.add_argument("--output", "-o", metavar="DIR", help="write chunk files into DIR (default: CSV to stdout)")
    p.add_argument("--resume", action="store_true", help="keep the chunks already in --output DIR")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet",
                   help="chunk file format (default parquet)")
    p.add_argument("--plot", metavar="FILE", help="save a figure: criticality map (l1 over two parameters), "
                                                  "flutter-boundary map (hopf), or the margin histogram")
    p.add_argument("--speed", type=float, help="operating speed drawn as the flutter boundary in the --plot map")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    return p
