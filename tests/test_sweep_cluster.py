"""normalform.sweep on a real dask.distributed cluster started by the test on 127.0.0.1.

A scheduler and two worker processes (``dask scheduler`` / ``dask worker --no-nanny``, so a
killed worker stays dead) are started with subprocess and shut down at the end.  Shown here:
the cluster gives the same results as the local cluster and as a run in this process; an
interrupted sweep (the CLI process killed) resumed with ``--resume`` computes only the missing
chunks; a worker killed while it holds tasks does not stop the sweep, its tasks are re-run on
the other worker.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from normalform.cli import main
from normalform.sweep import read_sweep, sweep

from conftest import MODELS

distributed = pytest.importorskip("distributed")

RIG = str(MODELS / "flutter_rig.py")
BIN = Path(sys.executable).parent
FOLD_GRID = ["k_a2=600:900:2", "k_a3=4000:5500:3"]  # 6 subcritical samples, folds between ~13 and ~16 m/s
# 20 samples (FOLD_GRID's 6 among them): long enough that an interruption after 2 chunks is never too late
RESUME_GRID = ["k_a2=600:900:4", "k_a3=4000:5500:5"]
NTST = {"ntst": 20}


def _dask(*args, log):
    exe = BIN / "dask" if (BIN / "dask").exists() else shutil.which("dask")
    return subprocess.Popen([str(exe), *args], stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "MPLBACKEND": "Agg"})


class Cluster:
    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.log = open(tmp / "cluster.log", "w")
        self.scheduler = _dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", ":0",
                               "--scheduler-file", str(self.file), log=self.log)
        deadline = time.time() + 60
        while not self.file.exists() and time.time() < deadline:
            time.sleep(0.1)
        assert self.file.exists(), "the scheduler did not start"
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = {}
        for name in ("w1", "w2"):
            self.start_worker(name)
        self.client = distributed.Client(self.address, timeout="30s")
        self.client.wait_for_workers(2, timeout=90)

    def start_worker(self, name):
        self.workers[name] = _dask("worker", self.address, "--nworkers", "1", "--nthreads", "1", "--no-nanny",
                                   "--name", name, "--host", "127.0.0.1", "--dashboard-address", ":0", log=self.log)

    def worker_address(self, name):
        for addr, info in self.client.scheduler_info()["workers"].items():
            if info.get("name") == name:
                return addr
        return None

    def close(self):
        self.client.close()
        for p in [*self.workers.values(), self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers.values(), self.scheduler]:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        self.log.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("dask"))
    yield c
    c.close()


@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    return {"dir": tmp_path_factory.mktemp("resume") / "out"}


def test_cluster_gives_the_local_results(cluster):
    grid = ["k_a=50:58:2", "k_a3=3000:6000:2"]
    q = "hopf,omega,l1,criticality"
    remote = sweep(RIG, grid, quantities=q, scheduler=cluster.address, chunk_size=1)
    meta = remote.attrs["normalform"]
    assert meta["executor"] == f"cluster at {cluster.address}" and meta["dashboard"].startswith("http://")
    used = {m["worker"] for m in meta["computed_by"].values()}
    assert used <= set(cluster.client.scheduler_info()["workers"]) and len(used) == 2  # both workers ran chunks
    local = sweep(RIG, grid, quantities=q, workers=2, chunk_size=1)  # the default: a local cluster
    assert local.attrs["normalform"]["executor"] == "local cluster"
    here = sweep(RIG, grid, quantities=q, scheduler="synchronous")
    for other in (local, here):
        pd.testing.assert_frame_equal(remote, other, check_exact=False, rtol=1e-12, atol=1e-15)
    assert (remote["error"] == "").all()


def test_interrupted_sweep_resumes_only_the_missing_chunks(cluster, resumed, capsys):
    out = resumed["dir"]
    argv = ["sweep", RIG, "--over", *RESUME_GRID, "--quantities", "hopf,l1,fold", "--scheduler", cluster.address,
            "--chunk-size", "1", "--continuation", "ntst=20", "--output", str(out)]
    proc = subprocess.Popen([str(BIN / "normalform"), *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while len(list(out.glob("part-*.parquet"))) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)  # an interruption: no clean-up in the sweep process
    proc.wait(timeout=30)
    written = sorted(out.glob("part-*.parquet"))
    assert 2 <= len(written) < 20, f"the interruption came too late ({len(written)} of 20 chunks written)"
    before = {p.name: p.stat().st_mtime_ns for p in written}
    code = main(argv + ["--resume"])
    err = capsys.readouterr().err
    assert code == 0
    m = re.search(r"(\d+) of 20 chunks computed, (\d+) already written", err)
    assert m and int(m.group(1)) == 20 - len(written) and int(m.group(2)) == len(written), err
    assert {p.name: p.stat().st_mtime_ns for p in written} == before  # finished chunks untouched
    df = read_sweep(out)
    assert len(df) == 20 and (df["error"] == "").all() and df["fold"].between(12.0, 17.9).all()
    resumed["frame"] = df


def test_worker_killed_mid_sweep_its_tasks_rerun(cluster, resumed):
    killed = {}

    def kill_one(info):
        if killed:
            return
        proc = cluster.client.processing()
        victim = next(name for name in ("w2", "w1")
                      if proc.get(cluster.worker_address(name)))  # a worker holding a task right now
        killed["name"], killed["address"] = victim, cluster.worker_address(victim)
        killed["chunks"] = sorted(int(str(k).rsplit("-", 1)[1]) for k in proc[killed["address"]])
        cluster.workers[victim].send_signal(signal.SIGKILL)
        cluster.workers[victim].wait(timeout=30)

    df = sweep(RIG, FOLD_GRID, quantities="hopf,l1,fold", scheduler=cluster.address, chunk_size=1, continuation=NTST,
               on_chunk=kill_one)
    meta = df.attrs["normalform"]
    assert killed and killed["chunks"], "no worker was killed while holding a task"
    assert meta["chunks_computed"] == 6 and meta["chunks_failed"] == [] and (df["error"] == "").all()
    for i in killed["chunks"]:  # the killed worker's tasks ran again, on the survivor
        assert meta["computed_by"][i]["worker"] != killed["address"]
    # the same numbers as the interrupted-and-resumed run of the previous test
    if "frame" in resumed:
        ref = resumed["frame"]
        ref = ref[ref["k_a2"].isin(df["k_a2"]) & ref["k_a3"].isin(df["k_a3"])]
        assert len(ref) == 6
        pd.testing.assert_frame_equal(df.reset_index(drop=True), ref.reset_index(drop=True), check_exact=False,
                                      rtol=1e-10)
