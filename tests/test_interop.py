"""The FMUs and the paper's SSP archives in other people's FMI tools.

Third-party importers, from ``<repo>/../shared/tools`` (see its README): the
FMU Compliance Checker (a plain C host) and OMSimulator (Python API, and its
command line's import path); plus hosts of the project's own in
``tests/hosts``: a C host compiled here with ``cc`` and an fmpy host, which
run instantiate / steps / FMU state / free cycles in one process and must exit
0 under glibc's malloc checks, and valgrind on a pythonfmu FMU without and
with the wrapper patch (:mod:`cosim.fmi.wrapper_patch`). A test whose tool is
missing skips with one line saying which.
"""

from __future__ import annotations

import csv
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from shared_tools import compliance_check, tool

from cosim.cosimulation import simulate
from cosim.fmi.build import ensure_built
from cosim.fmi.wrapper_patch import DESTRUCTOR, WrapperPatchError, patch_wrapper
from cosim.io.ssp_pack import paper_system_path
from cosim.physics.structure import SystemParameters

if not sys.platform.startswith("linux"):
    pytest.skip(
        "the FMUs' C wrapper is patched and checked for linux64 only", allow_module_level=True
    )

REPO = Path(__file__).resolve().parents[1]
HOSTS = Path(__file__).resolve().parent / "hosts"
PAPER = SystemParameters()
H = PAPER.time_step
CLEARANCE = np.array([b.clearance for b in PAPER.bearings])
FMU_NAMES = ("GearShaftStructure", "ShortJournalBearing", "LinearJournalBearing",
             "FiniteJournalBearing")  # fmt: skip
#: the C host also runs these parameter sets: the structure on the finite film model
#: (its static search and modal basis on the shipped table) and the finite bearing at
#: the other shipped L/D — the paths that must keep scipy's _uarray out
C_HOST_CASES = [(name, {}) for name in FMU_NAMES] + [
    ("GearShaftStructure", {"film_model": 1}),
    ("FiniteJournalBearing", {"length": 0.035}),
]
MALLOC_DEBUG = Path("/lib/x86_64-linux-gnu/libc_malloc_debug.so.0")
PYTHONFMU_WRAPPER = "resources/binaries/linux64/libpythonfmu-export.so"


def _tool(name: str) -> Path:
    return tool(name)


def _libpython() -> str:
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / (
        sysconfig.get_config_var("LDLIBRARY") or ""
    )
    if not path.is_file():
        pytest.skip(f"no shared libpython ({path}): a C host cannot embed this Python")
    return str(path)


def c_host_env(malloc_check: bool = True) -> dict[str, str]:
    """Environment for a C host of a pythonfmu FMU: this venv first on PATH (the
    embedded interpreter finds numpy there), libpython preloaded, and glibc's
    malloc checks (MALLOC_CHECK_=3 needs libc_malloc_debug since glibc 2.34)."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    preload = [_libpython()]
    if malloc_check:
        env["MALLOC_CHECK_"] = "3"
        if MALLOC_DEBUG.is_file():
            preload.append(str(MALLOC_DEBUG))
    env["LD_PRELOAD"] = " ".join(preload)
    return env


@pytest.fixture(scope="module")
def fmus() -> dict[str, Path]:
    return ensure_built()


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    return build_c_host(tmp_path_factory)


def build_c_host(tmp_path_factory) -> Path:
    """tests/hosts/fmi2_cycles.c compiled with ``cc`` (the test skips without one)."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) to build the C host")
    exe = tmp_path_factory.mktemp("host") / "fmi2_cycles"
    subprocess.run(
        [cc, "-O1", "-Wall", "-o", str(exe), str(HOSTS / "fmi2_cycles.c"), "-ldl", "-lm"],
        check=True,
    )
    return exe


def extracted(fmu: Path, folder: Path) -> tuple[Path, str, str]:
    """(shared library, GUID, resources URI) of ``fmu`` extracted into ``folder``."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    md = read_model_description(str(fmu))
    library = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return library, md.guid, (folder / "resources").as_uri()


def run_c_host(host, library, guid, uri, env, cycles=10, steps=100, timeout=300, args=("0",)):
    return subprocess.run(
        [str(host), str(library), guid, uri, repr(H), str(cycles), str(steps), *args],
        capture_output=True, text=True, env=env, timeout=timeout,
    )  # fmt: skip


def host_arguments(fmu: Path, parameters: dict) -> list[str]:
    """The C host's arguments: parameters as int:VR=VALUE / real:VR=VALUE, then the
    value references of every Real output (read, checked finite and restored)."""
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    out = []
    for name, value in parameters.items():
        v = variables[name]
        out.append(f"{'int' if v.type == 'Integer' else 'real'}:{v.valueReference}={value!r}")
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    assert outputs, fmu
    return [*out, *(str(v.valueReference) for v in outputs)]


# --------------------------------------------------------------------------
# the wrapper patch, on the binary
# --------------------------------------------------------------------------


def _pythonfmu_wrapper() -> bytes:
    import pythonfmu

    return (Path(pythonfmu.__file__).parent / PYTHONFMU_WRAPPER).read_bytes()


def test_built_fmus_run_one_fini_array_slot_fewer_than_pythonfmus_wrapper(fmus, tmp_path):
    """readelf (binutils) reads the built binaries: DT_FINI_ARRAYSZ is 8 where
    pythonfmu ships 16, and the slot left out is onLibraryUnload's address."""
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("no readelf (binutils)")
    original = tmp_path / "original.so"
    original.write_bytes(_pythonfmu_wrapper())

    def fini_size(path):
        dyn = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True).stdout
        (line,) = [ln for ln in dyn.splitlines() if "FINI_ARRAYSZ" in ln]
        return int(line.split()[-2])

    symbols = subprocess.run([readelf, "-sW", str(original)], capture_output=True, text=True)
    (unload,) = [ln.split()[1] for ln in symbols.stdout.splitlines() if DESTRUCTOR in ln]
    relocs = subprocess.run([readelf, "-rW", str(original)], capture_output=True, text=True)
    assert fini_size(original) == 16
    for name, fmu in fmus.items():
        library, _, _ = extracted(fmu, tmp_path / name)
        assert fini_size(library) == 8, name
        assert library.read_bytes() != original.read_bytes()
    # the second (dropped) .fini_array slot is relocated to onLibraryUnload
    assert any(ln.split()[-1].lstrip("0") == unload.lstrip("0") for ln in relocs.stdout.splitlines()
               if "R_X86_64_RELATIVE" in ln)  # fmt: skip


def test_wrapper_patch_is_idempotent_and_refuses_a_layout_it_does_not_know():
    data = _pythonfmu_wrapper()
    once = patch_wrapper(data)
    assert once.status == "patched" and len(once.data) == len(data)
    assert sum(a != b for a, b in zip(once.data, data, strict=True)) == 1  # one byte: 16 -> 8
    assert patch_wrapper(once.data).status == "already patched"
    # the destructor's thunk changed (say, a pythonfmu built otherwise): refused
    i = data.index(bytes.fromhex("f30f1efae937dcffff"))  # endbr64; jmp finalizePythonInterpreter
    broken = data[: i + 4] + b"\x90" * 5 + data[i + 9 :]
    with pytest.raises(WrapperPatchError, match="thunk"):
        patch_wrapper(broken)
    # a library without that destructor is reported, not patched
    plain = Path(sys.executable).resolve().read_bytes()
    result = patch_wrapper(plain)
    assert result.status == "not patched" and result.data == plain


def test_valgrind_sees_the_use_after_free_only_in_the_unpatched_wrapper(fmus, c_host, tmp_path):
    """The bearing FMU in the C host under valgrind, once with pythonfmu's own
    wrapper put back: it reads freed memory in finalizePythonInterpreter at exit
    (the defect; deterministic here, where glibc catches it in about 1 run of 3);
    as built (patched), valgrind finds no access there. COSIM_NO_JIT: numba's
    compiler under valgrind is slow, and the defect does not depend on it."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("no valgrind")
    library, guid, uri = extracted(fmus["ShortJournalBearing"], tmp_path / "bearing")
    env = c_host_env(malloc_check=False)
    env.update(PYTHONMALLOC="malloc", COSIM_NO_JIT="1")  # (pymalloc confuses valgrind)
    patched = library.read_bytes()
    reports = {}
    for label, data in (("unpatched", _pythonfmu_wrapper()), ("patched", patched)):
        library.write_bytes(data)
        log = tmp_path / f"{label}.valgrind"
        done = subprocess.run(
            [valgrind, f"--log-file={log}", str(c_host), str(library), guid, uri, repr(H), "1",
             "2", "0"],
            capture_output=True, text=True, env=env, timeout=600,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr[-2000:]
        reports[label] = log.read_text()
    assert any(
        "Invalid read of size 4" in block and "finalizePythonInterpreter" in block
        and "free'd" in block
        for block in re.split(r"==\d+== \n", reports["unpatched"])  # one error per block
    ), reports["unpatched"][-3000:]  # fmt: skip
    assert "finalizePythonInterpreter" not in reports["patched"], reports["patched"][-3000:]


# --------------------------------------------------------------------------
# the FMU Compliance Checker
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", FMU_NAMES)
def test_compliance_checker_passes_each_fmu_three_times(fmus, tmp_path, name):
    env = c_host_env(malloc_check=False)
    for run in range(3):
        _, values = compliance_check(fmus[name], tmp_path, H, env, f"run {run}", str(run))
        assert values.shape[0] >= 32 and np.all(np.isfinite(values)), name


# --------------------------------------------------------------------------
# OMSimulator
# --------------------------------------------------------------------------


def _omsimulator(mode: str, system: Path, stop: float, result: Path) -> None:
    folder = _tool("omsimulator")
    env = dict(os.environ)
    done = subprocess.run(
        [sys.executable, str(HOSTS / "oms_run.py"), mode, str(folder), str(system), repr(stop),
         repr(H), str(result)],
        capture_output=True, text=True, env=env, cwd=result.parent, timeout=600,
    )  # fmt: skip
    if done.returncode == 3:
        pytest.skip(done.stderr.strip().splitlines()[-1])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]


def _oms_rows(result: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    with open(result, newline="") as f:
        rows = list(csv.DictReader(f))
    time = np.array([float(r["time"]) for r in rows])
    # "<model.>system.component.variable" -> "component.variable"
    series = {
        ".".join(k.split(".")[-2:]): np.array([float(r[k]) for r in rows])
        for k in rows[0]
        if k != "time"
    }
    return time, series


def _explicit_positions(tmp_path: Path, bearing: str, periods: int) -> np.ndarray:
    simulate(None, tmp_path, coupling="explicit", periods=periods, bearing=bearing)
    with open(tmp_path / "results.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    return np.array([[float(last[f"b{b}_{q}"]) for q in "xy"] for b in range(1, 5)])


@pytest.mark.parametrize("bearing", ["nonlinear", "linear", "finite"])
def test_omsimulator_python_api_runs_the_unmodified_archive_as_the_explicit_coupling(
    tmp_path, bearing
):
    """OMSimulator exchanges values once per step, which is our explicit coupling:
    the journals at the last step agree to 1e-6 C (a parameter it failed to apply,
    e.g. bearing 3's clearance or speed, moves them by 0.1 C or more). The rows
    OMSimulator writes at the stop time, after its last full step, include the
    one after its tiny remainder step: they must all equal that step's outputs
    (a remainder run as a Newmark step doubled the mesh force). The finite archive
    also needs its Integer structure.film_model = 1 applied (on the short model the
    structure starts ~1e-2 C away)."""
    periods = 8
    stop = periods * 32 * H
    result = tmp_path / "oms.csv"
    _omsimulator("api", paper_system_path(bearing), stop, result)
    time, series = _oms_rows(result)
    assert time[-1] == pytest.approx(stop, rel=1e-12)
    end = np.abs(time - stop) <= 1e-6 * H
    ours = _explicit_positions(tmp_path / "explicit", bearing, periods)
    theirs = np.array([[series[f"structure.b{b}_{q}"][-1] for q in "xy"] for b in range(1, 5)])
    assert np.max(np.abs(theirs - ours) / CLEARANCE[:, None]) < 1e-6
    md = read_model_description(str(ensure_built()["GearShaftStructure"]))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert end.sum() >= 2
    for name in outputs:
        values = series[f"structure.{name}"][end]
        assert np.allclose(values, values[0], rtol=1e-9, atol=1e-300), name
    # the bearings' speeds come from the structure through the connection
    for b in range(1, 5):
        assert series[f"bearing{b}.omega"][-1] == pytest.approx(PAPER.bearing_speed(b - 1))


@pytest.mark.parametrize("bearing", ["nonlinear", "finite"])
def test_omsimulator_command_line_import_runs_the_archive_with_its_parameters(tmp_path, bearing):
    """oms_importFile, the command line's path (OMSimulator's C++ SSP loader, not
    the Python API's), refuses an SSD without OMSimulator's SimulationInformation
    annotation ('[NewSystem] internal error'); the paper's SSDs carry one (fixed-step
    master at the Newmark step). It applies the full-name parameters too: the
    journals equal the explicit coupling's."""
    periods = 2
    result = tmp_path / "cli.csv"
    _omsimulator("cli", paper_system_path(bearing), periods * 32 * H, result)
    time, series = _oms_rows(result)
    assert time[-1] == pytest.approx(periods * 32 * H, rel=1e-9)
    steps = np.unique(np.round(time / H, 6))
    assert len(steps) == periods * 32 + 1  # its fixed step is the annotation's, the Newmark step
    ours = _explicit_positions(tmp_path / "explicit", bearing, periods)
    theirs = np.array([[series[f"structure.b{b}_{q}"][-1] for q in "xy"] for b in range(1, 5)])
    assert np.max(np.abs(theirs - ours) / CLEARANCE[:, None]) < 1e-6
    assert math.isfinite(series["structure.mesh_force"][-1])


# --------------------------------------------------------------------------
# the composite FMU (cosim build --composite): fmpy and nested pythonfmu FMUs in a C host
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def composite() -> Path:
    from cosim.fmi.composite_build import ensure_composite

    return ensure_composite(paper_system_path(), REPO / "build" / "composite")


def test_c_host_runs_the_composite_with_its_nested_fmus_and_exits_clean(
    composite, c_host, tmp_path
):
    """GearTransmission loads the structure and bearing FMUs (pythonfmu too) through
    fmpy inside its own embedded interpreter: a plain C host runs cycles of it under
    MALLOC_CHECK_=3, state restored, exit 0 (kept short here: one process of 3 cycles
    of 10 steps; 10 × 10 cycles of 100 steps passed when it was built, see
    docs/guide/composite-fmu.md)."""
    library, guid, uri = extracted(composite, tmp_path / "composite")
    env = c_host_env()
    args = host_arguments(composite, {})
    done = run_c_host(c_host, library, guid, uri, env, cycles=3, steps=10, args=args)
    assert done.returncode == 0, f"exit {done.returncode}: {done.stderr[-2000:]}"
    assert "3 cycles of 10 steps: ok" in done.stdout


def test_compliance_checker_passes_the_composite(composite, tmp_path):
    """One run here (3 of 3 passed when it was built): exit 0, no [ERROR]/[FATAL],
    32 finite rows."""
    _, values = compliance_check(composite, tmp_path, H, c_host_env(malloc_check=False))
    assert values.shape[0] >= 32 and np.all(np.isfinite(values))
