"""Hosts that exit clean, part 1: the project's C host (tests/hosts/fmi2_cycles.c)
runs each FMU's instantiate / steps / FMU state / free cycles in one process, ten
processes in a row, under glibc's malloc checks.

Split from test_interop.py (whose helpers and fixtures it uses) so that the suite's
two processes share the heaviest checks (make test runs pytest-xdist by file).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_interop import (
    C_HOST_CASES,
    build_c_host,
    c_host_env,
    extracted,
    host_arguments,
    run_c_host,
)

from cosim.fmi.build import ensure_built


@pytest.fixture(scope="module")
def fmus() -> dict[str, Path]:
    return ensure_built()


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    return build_c_host(tmp_path_factory)


@pytest.mark.parametrize(
    "name, parameters",
    C_HOST_CASES,
    ids=[f"{n}{'-' * bool(p)}{','.join(p)}" for n, p in C_HOST_CASES],
)
def test_c_host_runs_ten_cycles_and_exits_clean_ten_times_in_a_row(
    fmus, c_host, tmp_path, name, parameters
):
    """10 × (instantiate, 100 doStep, get/set/free state, terminate, free) in one
    process, ten processes in a row, under MALLOC_CHECK_=3: exit 0 every time
    (the unpatched wrapper aborted with a corrupted heap in about 1 of 3; scipy's
    _uarray, loaded by a finite-bearing static search with scipy.optimize, made the
    C hosts crash at exit too)."""
    library, guid, uri = extracted(fmus[name], tmp_path / name)
    env = c_host_env()
    args = host_arguments(fmus[name], parameters)
    for run in range(10):
        done = run_c_host(c_host, library, guid, uri, env, args=args)
        assert done.returncode == 0, f"run {run}: exit {done.returncode}: {done.stderr[-2000:]}"
        assert "10 cycles of 100 steps: ok" in done.stdout
