"""Start-up time of the command line and of ``import normalform``, against a bare ``import numpy``.

Each command runs in a fresh interpreter (subprocess), ``REPEAT`` times (default 7); the median
wall time is printed with its ratio to ``python -c "import numpy"`` measured in the same run.

Run:  python benchmarks/bench_startup.py   (BENCH_STARTUP_REPEAT=n to change the repeats)
The machine is noisy (2 shared cores): compare the ratios measured in one run.

Bytecode is cached for the run (``PYTHONDONTWRITEBYTECODE`` is dropped and a temporary
``PYTHONPYCACHEPREFIX`` used), as an installed package has it: an environment that forbids writing
bytecode would otherwise time the compilation of every source file at every start.
"""

from __future__ import annotations

import atexit
import os
import shutil
import statistics
import subprocess
import tempfile
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "stuart_landau.toml"
REPEAT = int(os.environ.get("BENCH_STARTUP_REPEAT", "7"))
CLI = [sys.executable, "-m", "normalform"]

COMMANDS = [
    ("python -c 'import numpy'", [sys.executable, "-c", "import numpy"], 0),
    ("python -c 'import normalform'", [sys.executable, "-c", "import normalform"], 0),
    ("normalform --help", [*CLI, "--help"], 0),
    ("normalform report --order x MODEL (argument error)", [*CLI, "report", "--order", "x", str(MODEL)], 2),
    ("normalform report MODEL (stuart_landau.toml)", [*CLI, "report", str(MODEL)], 0),
]


_PYCACHE = tempfile.mkdtemp(prefix="normalform-bench-pycache-")
atexit.register(shutil.rmtree, _PYCACHE, ignore_errors=True)


def median_time(argv, expected_code) -> float:
    times = []
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(MPLBACKEND="Agg", PYTHONPATH=str(ROOT), PYTHONPYCACHEPREFIX=_PYCACHE)
    subprocess.run(argv, capture_output=True, cwd=ROOT, env=env)  # warm the file cache (not timed)
    for _ in range(REPEAT):
        t = time.perf_counter()
        out = subprocess.run(argv, capture_output=True, cwd=ROOT, env=env)
        times.append(time.perf_counter() - t)
        if out.returncode != expected_code:
            raise SystemExit(f"{argv}: exit status {out.returncode}, expected {expected_code}:\n"
                             f"{out.stderr.decode()}")
    return statistics.median(times)


def main() -> None:
    print(f"start-up, median of {REPEAT} runs in fresh interpreters ({sys.executable})")
    print(f"{'command':55s} {'seconds':>8s} {'x numpy':>8s}")
    base = None
    for label, argv, code in COMMANDS:
        t = median_time(argv, code)
        base = base or t
        print(f"{label:55s} {t:8.3f} {t / base:8.2f}")


if __name__ == "__main__":
    main()
