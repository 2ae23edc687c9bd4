"""Hosts that exit clean, part 2: the project's fmpy host (tests/hosts/fmpy_cycles.py)
and `cosim run` itself, ten processes in a row under glibc's malloc checks.

Split from test_interop.py (whose helpers and fixtures it uses) so that the suite's
two processes share the heaviest checks (make test runs pytest-xdist by file).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_interop import FMU_NAMES, HOSTS, MALLOC_DEBUG, H

from cosim.fmi.build import ensure_built


@pytest.fixture(scope="module")
def fmus() -> dict[str, Path]:
    return ensure_built()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmpy_host_runs_ten_cycles_and_exits_clean_ten_times_in_a_row(fmus, tmp_path, name):
    env = dict(os.environ, MALLOC_CHECK_="3")
    if MALLOC_DEBUG.is_file():
        env["LD_PRELOAD"] = str(MALLOC_DEBUG)
    for run in range(10):
        done = subprocess.run(
            [sys.executable, str(HOSTS / "fmpy_cycles.py"), str(fmus[name]), repr(H), "10",
             "100"],
            capture_output=True, text=True, env=env, timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, f"run {run}: exit {done.returncode}: {done.stderr[-2000:]}"
        assert "10 cycles of 100 steps: ok" in done.stdout


def test_cosim_run_exits_clean_ten_times_in_a_row(tmp_path):
    cosim = Path(sys.executable).parent / "cosim"
    env = dict(os.environ, MALLOC_CHECK_="3")
    if MALLOC_DEBUG.is_file():
        env["LD_PRELOAD"] = str(MALLOC_DEBUG)
    for run in range(10):
        out = tmp_path / f"run{run}"
        done = subprocess.run(
            [str(cosim), "run", "--periods", "1", "--coupling", "explicit", "--out", str(out)],
            capture_output=True, text=True, env=env, timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, f"run {run}: exit {done.returncode}: {done.stderr[-2000:]}"
        assert json.loads((out / "summary.json").read_text())["status"] == "ok"
