"""normalform.sweep in this process: kernel and engine paths against independent references,
failing samples, input errors before any work, chunked output, resume, progress, plots.

References that do not share the sweep's code path: the closed form of l1 on the flutter rig,
Kuznetsov's invariant formulas (normalform.forms, a separate numeric algorithm), the Hopf
point located by a fresh bracket scan (hopf_point on a model with changed defaults), and direct
continue_from_hopf runs with other settings.  The cluster tests are in test_sweep_cluster.py,
the uncertainty tests in test_sweep_uncertainty.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from normalform import continue_from_hopf, hopf_point, invariant_coefficients
from normalform.errors import OptionError, OptionTypeError, OutputPathError, ParameterError
from normalform.progress import ProgressEvent
from normalform.cli import main
from normalform.sweep import criticality_map, flutter_boundary_map, read_sweep, sweep

from conftest import MODELS

pytest.importorskip("pyarrow")

RIG = str(MODELS / "flutter_rig.py")
A2, B3 = 8.41498836514642e-7, 4.5500633998122e-5  # l1 = A2 k_a2^2 - B3 k_a3 on the rig (issue 15, README)
GRID = ["k_a2=0:1500:61", "k_a3=-2000:8000:51"]


def l1_formula(k2, k3):
    return A2 * np.asarray(k2) ** 2 - B3 * np.asarray(k3)


def invariant_l1(system, values, order=1):
    hp = hopf_point(system.with_defaults(**values))
    return invariant_coefficients(system, x0=hp.equilibrium, parameter_values={**values, "U": hp.value}, omega=hp.omega, order=order)


@pytest.fixture(scope="module")
def grid():
    return sweep(RIG, GRID, quantities="hopf,omega,l1,criticality", scheduler="synchronous")


# ---------------------------------------------------------------------- kernel path
def test_kernel_grid_l1_closed_form_and_criticality_curve(grid, flutter_rig):
    df = grid
    meta = df.attrs["normalform"]
    assert len(df) == 61 * 51 and list(df.columns) == ["k_a2", "k_a3", "hopf", "omega", "l1", "criticality", "error"]
    assert meta["linear_part_parameters"] == [] and meta["executor"] == "in-process"
    assert set(meta["kernel_quantities"]) == {"hopf", "omega", "l1", "criticality"}
    assert (df["error"] == "").all()
    k2, k3, l1 = df["k_a2"].to_numpy(), df["k_a3"].to_numpy(), df["l1"].to_numpy()
    err = np.abs(l1 - l1_formula(k2, k3))
    assert err.max() < 1e-12
    # negative control: a coefficient wrong in its 9th digit is caught by this tolerance
    assert np.abs(l1 - (A2 * (1 + 1e-9) * k2**2 - B3 * k3)).max() > 1e-12
    # the Hopf point does not depend on the nonlinear stiffnesses: a fresh bracket scan gives it
    hp = hopf_point(flutter_rig)
    assert np.allclose(df["hopf"], hp.value, rtol=0, atol=1e-12) and np.allclose(df["omega"], hp.omega, atol=1e-12)
    # criticality changes sign exactly on the curve k_a3 = (A2 / B3) k_a2^2
    curve = A2 / B3 * k2**2
    crit = df["criticality"].astype(str).to_numpy()
    off = np.abs(k3 - curve) > 1e-6 * (1 + curve)
    assert np.all(crit[off & (k3 < curve)] == "subcritical")
    assert np.all(crit[off & (k3 > curve)] == "supercritical")
    assert crit[(k2 == 0) & (k3 == 0)][0] == "degenerate"  # l1 = 0 exactly at the origin
    switches = lambda s: int(np.sum(np.diff(s.to_numpy()) != 0))  # noqa: E731
    per_column = df.assign(sub=crit == "subcritical").groupby("k_a2")["sub"].apply(switches)
    assert set(per_column[per_column.index > 20].tolist()) <= {0, 1}
    assert per_column.sum() > 20  # the curve crosses the grid in many columns


def test_criticality_on_the_curve_is_degenerate():
    k2 = np.array([300.0, 600.0, 900.0])
    on = A2 / B3 * k2**2
    pts = pd.DataFrame({"k_a2": np.repeat(k2, 3), "k_a3": np.ravel([[c * (1 - 1e-6), c, c * (1 + 1e-6)] for c in on])})
    df = sweep(RIG, samples=pts, quantities="l1,criticality")
    assert df["criticality"].astype(str).tolist() == ["subcritical", "degenerate", "supercritical"] * 3


def test_kernel_l1_against_invariant_formulas(grid, flutter_rig):
    """Kuznetsov's invariant formulas (an independent algorithm) at three grid points."""
    for k2, k3 in ((1500.0, -2000.0), (750.0, 5000.0), (250.0, 8000.0)):
        row = grid[(grid["k_a2"] == k2) & (grid["k_a3"] == k3)].iloc[0]
        ic = invariant_l1(flutter_rig, {"k_a2": k2, "k_a3": k3})
        assert row["l1"] == pytest.approx(ic.l1, rel=1e-9)


def test_fold_at_three_samples_equals_direct_continuation(flutter_rig):
    """Three grid samples (and a supercritical one): the sweep's fold vs a direct continue_from_hopf
    with the default step budget and no target or bracket (the sweep stops at U_H + window)."""
    pts = pd.DataFrame({"k_a2": [750.0, 1000.0, 500.0, 500.0], "k_a3": [5000.0, 3000.0, 3000.0, 5000.0]})
    df = sweep(RIG, samples=pts, quantities="l1,fold", scheduler="synchronous")
    assert (df["error"] == "").all()
    for i in range(3):
        vals = pts.iloc[i].to_dict()
        direct = continue_from_hopf(flutter_rig, parameter_values=vals, max_steps=40)
        assert direct.folds, vals
        assert df.loc[i, "fold"] == pytest.approx(direct.folds[0].value, rel=1e-8)
        assert df.loc[i, "l1"] > 0 and df.loc[i, "fold"] < hopf_point(flutter_rig).value
    assert df.loc[3, "l1"] < 0 and math.isnan(df.loc[3, "fold"])  # supercritical: no fold below U_H
    assert len({round(v, 3) for v in df["fold"][:3]}) == 3  # three different folds


# ---------------------------------------------------------------------- engine path
def test_engine_path_where_the_linear_part_changes(flutter_rig, monkeypatch):
    import normalform.sweep._compute as compute

    scans = []
    real = compute.hopf_point
    monkeypatch.setattr(compute, "hopf_point", lambda *a, **k: scans.append(1) or real(*a, **k))
    df = sweep(RIG, ["k_a=50:58:3", "k_a3=3000:6000:3"], quantities="hopf,omega,l1,criticality,amplitude@17",
               scheduler="synchronous")
    meta = df.attrs["normalform"]
    assert meta["linear_part_parameters"] == ["k_a"] and meta["kernel_quantities"] == []
    assert not scans  # every Hopf point came from Newton started at the neighbouring sample
    assert (df["error"] == "").all()
    for i in (0, 4, 8):
        ka, k3 = df.loc[i, "k_a"], df.loc[i, "k_a3"]
        hp = hopf_point(flutter_rig.with_defaults(k_a=ka, k_a3=k3))  # fresh bracket scan
        assert df.loc[i, "hopf"] == pytest.approx(hp.value, abs=1e-10)
        assert df.loc[i, "omega"] == pytest.approx(hp.omega, abs=1e-10)
        ic = invariant_l1(flutter_rig, {"k_a": ka, "k_a3": k3})
        assert df.loc[i, "l1"] == pytest.approx(ic.l1, rel=1e-8)
        assert str(df.loc[i, "criticality"]) == ("subcritical" if ic.l1 > 0 else "supercritical")
    # amplitude@17: the normal-form LCO predictor; NaN where U = 17 is above the (subcritical) Hopf speed
    above = df["hopf"] < 17
    assert df.loc[above, "amplitude@17"].isna().all() and df.loc[~above, "amplitude@17"].gt(0).all()


def test_engine_and_kernel_paths_agree(flutter_rig):
    """l1, l2 compiled once (symbolic k_a2, k_a3) vs one numeric normal form per sample; l2 vs Kuznetsov."""
    kw = dict(quantities="l1,l2,criticality", scheduler="synchronous")
    fast = sweep(RIG, ["k_a2=200:1200:2", "k_a3=1000:7000:2"], **kw)
    slow = sweep(RIG, ["k_a2=200:1200:2", "k_a3=1000:7000:2"], vectorise=False, **kw)
    assert fast.attrs["normalform"]["inputs"]["order"] == 5
    assert slow.attrs["normalform"]["linear_part_parameters"] == ["k_a2", "k_a3"]
    assert np.allclose(fast["l1"], slow["l1"], rtol=1e-10, atol=1e-14)
    assert np.allclose(fast["l2"], slow["l2"], rtol=1e-8, atol=1e-14)
    assert (fast["criticality"] == slow["criticality"]).all()
    ic = invariant_l1(flutter_rig, {"k_a2": 1200.0, "k_a3": 1000.0}, order=2)
    assert fast.loc[2, "l2"] == pytest.approx(ic.l2, rel=1e-6)


# ---------------------------------------------------------------------- failures are kept
def test_failing_samples_are_recorded_not_dropped():
    pts = pd.DataFrame({"k_a": [54.11, 400.0, 54.11], "k_a2": [500.0, 500.0, 1000.0], "k_a3": [3000.0, 3000.0, 3000.0]})
    events = []
    df = sweep(RIG, samples=pts, quantities="hopf,l1,fold", scheduler="synchronous", continuation={"max_steps": 29},
               progress=events.append)
    assert len(df) == 3 and df["k_a"].tolist() == [54.11, 400.0, 54.11]
    # one ProgressEvent per chunk (one sample each here): samples done, and the failures the frame records
    assert all(isinstance(e, ProgressEvent) and e.task == "sweep" and e.total == 3 for e in events)
    assert [e.done for e in events] == [1, 2, 3]
    by_chunk = {e.data["chunk"]: e.data["failures"] for e in events}
    assert by_chunk == {i: int(df.loc[i, "error"] != "") for i in range(3)} == {0: 0, 1: 1, 2: 1}
    assert df.loc[0, "error"] == "" and np.isfinite(df.loc[0, ["hopf", "l1", "fold"]].astype(float)).all()
    assert df.loc[1, "error"].startswith("hopf: HopfNotFoundError") and df.loc[1, ["hopf", "l1", "fold"]].isna().all()
    assert df.loc[2, "error"].startswith("fold: MaxStepsError")  # the continuation ran out of steps ...
    assert np.isfinite(df.loc[2, "hopf"]) and np.isfinite(df.loc[2, "l1"])  # ... the other quantities stand


# ---------------------------------------------------------------------- errors before any work
@pytest.fixture
def no_work(monkeypatch):
    """Any Hopf computation or cluster start-up fails the test: errors must come first."""
    import normalform.sweep._compute as compute
    import normalform.sweep._run as run

    def boom(*a, **k):
        raise AssertionError("work started before the input error was reported")

    monkeypatch.setattr(run, "hopf_point", boom)  # where the sweep looks the Hopf search up
    monkeypatch.setattr(compute, "hopf_point", boom)
    monkeypatch.setattr(run, "executor", boom)


@pytest.mark.parametrize("argv, message", [
    (["--over", "k_a2=0:1500"], "--over expects NAME=LO:HI:N with three ':'-separated fields"),
    (["--over", "k_a2:0:1500:3"], "--over expects NAME=LO:HI:N"),
    (["--over", "k_a2=0:abc:3"], "'abc' is not a number"),
    (["--over", "k_a2=0:1500:2.5"], "must be a whole number of points"),
    (["--over", "k_a2=0:1500:0"], "N must be at least 1"),
    (["--over", "k_a2=0:inf:3"], "not a finite number"),
    (["--over", "k_b=0:1:3"], "'k_b' is not a parameter of model 'flutter_rig'"),
    (["--over", "U=10:20:3"], "'U' is the bifurcation parameter"),
    (["--over", "k_a2=0:1:3", "--quantities", "l1,foo"], "unknown quantity 'foo'"),
    (["--over", "k_a2=0:1:3", "--quantities", "l2", "--order", "3"], "l2 needs --order 5"),
    (["--over", "k_a2=0:1:3", "--resume"], "--resume continues a sweep written to --output"),
    (["--over", "k_a2=0:1:3", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers sizes the local"),
    (["--over", "k_a2=0:1:3", "--scheduler", "127.0.0.1:port"], "--scheduler expects a Dask scheduler address"),
    (["--over", "k_a2=0:1:3", "--samples", "x.csv"], "give exactly one of --over, --samples or --distribution"),
])
def test_cli_input_errors_before_any_work(capsys, no_work, argv, message):
    code = main(["sweep", RIG, *argv])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("normalform: error: ") and message in err, err
    assert "Traceback" not in err


def test_unknown_parameter_suggests_the_name(capsys, no_work):
    assert main(["sweep", RIG, "--over", "k_a4=0:1:3"]) == 2
    assert "Did you mean 'k_a" in capsys.readouterr().err
    with pytest.raises(ParameterError, match=r"over=: swept parameter 'k_a4' is not a parameter"):
        sweep(RIG, ["k_a4=0:1:3"])
    with pytest.raises(OptionError, match=r"over= expects NAME=LO:HI:N"):
        sweep(RIG, ["k_a2=0:1"])


def test_unwritable_output_directory_before_any_work(tmp_path, capsys, no_work):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    code = main(["sweep", RIG, "--over", "k_a2=0:1:3", "--output", str(blocker / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "--output" in err and "cannot be written" in err
    assert main(["sweep", RIG, "--over", "k_a2=0:1:3", "--output", str(blocker)]) == 2
    assert "is a file" in capsys.readouterr().err
    with pytest.raises(OutputPathError, match="output="):
        sweep(RIG, ["k_a2=0:1:3"], output=blocker / "out")


def test_output_directory_of_another_sweep_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    sweep(RIG, ["k_a2=0:1500:5"], quantities="l1", output=out)
    with pytest.raises(OutputPathError, match="already holds this sweep .* pass resume=True"):
        sweep(RIG, ["k_a2=0:1500:5"], quantities="l1", output=out)
    with pytest.raises(OutputPathError, match="holds a different sweep"):
        sweep(RIG, ["k_a2=0:1500:6"], quantities="l1", output=out, resume=True)
    assert main(["sweep", RIG, "--over", "k_a2=0:1500:5", "--quantities", "l1", "--output", str(out)]) == 2
    assert "pass --resume to compute only the missing chunks" in capsys.readouterr().err


# ---------------------------------------------------------------------- output, metadata, resume
def test_parquet_chunks_metadata_csv_and_resume(tmp_path):
    import pyarrow.parquet as pq

    from normalform import __version__

    out = tmp_path / "pq"
    df = sweep(RIG, ["k_a2=0:1500:20", "k_a3=0:6000:30"], quantities="l1,criticality", output=out, chunk_size=100)
    files = sorted(out.glob("part-*.parquet"))
    assert len(files) == 6 and df.attrs["normalform"]["chunks_computed"] == 6
    meta = json.loads(pq.read_schema(files[2]).metadata[b"normalform"])
    assert meta["version"] == __version__ and meta["toolkit"] == "normalform"
    assert meta["inputs"]["model"]["name"] == "flutter_rig" and len(meta["inputs"]["model"]["sha256"]) == 64
    assert meta["inputs"]["samples"]["axes"][0] == {"name": "k_a2", "lo": 0.0, "hi": 1500.0, "n": 20}
    assert meta["inputs"]["quantities"] == ["l1", "criticality"] and meta["chunk"] == 2 and meta["rows"] == [200, 300]
    assert "<q,q> = 1" in meta["convention"]
    back = read_sweep(out)
    pd.testing.assert_frame_equal(back, df, check_like=False)
    # an interrupted sweep: two chunk files lost; resume computes exactly those
    files[1].unlink()
    files[4].unlink()
    events = []
    again = sweep(RIG, ["k_a2=0:1500:20", "k_a3=0:6000:30"], quantities="l1,criticality", output=out, chunk_size=100,
                  resume=True, progress=events.append)
    assert again.attrs["normalform"]["chunks_computed"] == 2 and again.attrs["normalform"]["chunks_skipped"] == 4
    # progress counts the resumed samples: 400 were on disk, the two lost chunks finish the 600
    assert [(e.done, e.total, e.data["chunk"], e.data["rows"], e.data["failures"]) for e in events] == [
        (500, 600, 1, (100, 200), 0), (600, 600, 4, (400, 500), 0)]
    assert [e.data["path"] for e in events] == [str(files[1]), str(files[4])]
    events = []  # resumed with nothing left to do: one event, at the total
    sweep(RIG, ["k_a2=0:1500:20", "k_a3=0:6000:30"], quantities="l1,criticality", output=out, chunk_size=100,
          resume=True, progress=events.append)
    assert [(e.done, e.total, e.data["stage"]) for e in events] == [(600, 600, "resumed")]
    with pytest.raises(OptionTypeError, match="progress must be"):  # before any work
        sweep(RIG, ["k_a2=0:1500:20"], quantities="l1", output=tmp_path / "never", progress="yes")
    assert not (tmp_path / "never").exists()
    pd.testing.assert_frame_equal(again, df)
    # CSV: the same numbers (17 significant digits round-trip)
    csv = sweep(RIG, ["k_a2=0:1500:20", "k_a3=0:6000:30"], quantities="l1,criticality", output=tmp_path / "c",
                format="csv", chunk_size=100)
    assert len(list((tmp_path / "c").glob("part-*.csv"))) == 6
    pd.testing.assert_frame_equal(read_sweep(tmp_path / "c"), csv)
    assert np.array_equal(csv["l1"].to_numpy(), df["l1"].to_numpy())


def test_cli_sweep_csv_to_stdout_and_progress(capsys):
    code = main(["sweep", RIG, "--over", "k_a2=0:1500:4", "k_a3=0:6000:3", "--quantities", "l1,criticality",
                 "--progress"])
    cap = capsys.readouterr()
    assert code == 0
    lines = cap.out.strip().splitlines()
    assert lines[0] == "sample,k_a2,k_a3,l1,criticality,error" and len(lines) == 13
    row = lines[4].split(",")  # k_a2 = 500, k_a3 = 0
    assert float(row[1]) == 500 and float(row[3]) == pytest.approx(l1_formula(500, 0), abs=1e-15)
    assert row[4] == "subcritical"
    assert "sweep: 100%" in cap.err and "12/12" in cap.err  # the tqdm bar
    assert "12 samples, 0 failed" in cap.err


# ---------------------------------------------------------------------- plots
def test_criticality_map_shows_the_l1_zero_curve(grid):
    fig = criticality_map(grid)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "k_a2" and ax.get_ylabel() == "k_a3"
    assert "first Lyapunov coefficient" in fig.axes[1].get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:3] == ["l1 = 0", "subcritical (l1 > 0)", "supercritical (l1 < 0)"]
    # the black line a reader sees lies on the exact curve k_a3 = (A2/B3) k_a2^2 (grid-interpolation error only)
    from matplotlib.contour import ContourSet

    cs = [c for c in ax.collections if isinstance(c, ContourSet)][0]
    verts = np.vstack([p.vertices for p in cs.get_paths() if len(p.vertices)])
    inside = verts[:, 1] < 7900
    assert inside.sum() > 20
    dk2 = 25.0  # grid step in k_a2: linear interpolation of k2^2 errs by at most A2/B3 * dk2^2 / 4
    assert np.abs(verts[inside, 1] - A2 / B3 * verts[inside, 0] ** 2).max() < A2 / B3 * dk2**2 / 4 + 1e-6
    # and the cells are red where subcritical, blue where supercritical
    from normalform.sweep._plots import grid_of

    _, _, Z = grid_of(grid, "l1")
    mesh = ax.collections[0]
    rgba = mesh.to_rgba(mesh.get_array()).reshape(Z.shape + (4,))
    assert np.all(rgba[Z > 0][:, 0] > rgba[Z > 0][:, 2]) and np.all(rgba[Z < 0][:, 2] > rgba[Z < 0][:, 0])
    strong = np.abs(Z) > 0.2 * np.abs(Z).max()  # clearly red or blue, not white
    assert np.all(np.abs(rgba[strong][:, 0] - rgba[strong][:, 2]) > 0.2)


def test_flutter_boundary_map(flutter_rig):
    df = sweep(RIG, ["k_a=48:60:4", "x_a=0.2:0.3:3"], quantities="hopf", scheduler="synchronous")
    fig = flutter_boundary_map(df, speed=18.0)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "k_a" and ax.get_ylabel() == "x_a"
    assert fig.axes[1].get_ylabel() == "flutter speed (hopf)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["flutter boundary at 18"]
    from matplotlib.contour import ContourSet

    red = [c for c in ax.collections if isinstance(c, ContourSet) and list(c.levels) == [18.0]][0]
    verts = np.vstack([p.vertices for p in red.get_paths() if len(p.vertices)])
    for ka, xa in verts[[0, len(verts) // 2, -1]]:  # a reader's points on the red line really flutter at ~18
        u = hopf_point(flutter_rig.with_defaults(k_a=float(ka), x_a=float(xa))).value
        assert abs(u - 18.0) < 0.05
