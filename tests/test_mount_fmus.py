"""Mounted bearings through the FMUs (issue 20 item 4): the SystemStructure FMU's
bearing outputs are the journal's motion relative to its pedestal, the bearing force
input acts on journal and pedestal, and the pedestals' motion is an output.

Checks: the helical double reduction on a shared housing and a single pedestal
(examples/double_reduction/helical_mounted.toml) through its FMUs with the Newton
coupling equals its monolithic run; with the modal damping off, each pedestal's
recorded motion obeys its own equation of motion under the forces the bearing FMUs
gave (Newton's second law of the housing); OMSimulator runs the archive unmodified
and records the pedestals; a mount named like a bearing is refused.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from shared_tools import tool

from cosim.monolithic import simulate_system
from cosim.physics.system import load_system
from cosim.system_cosim import simulate_system_ssp, system_ssp_path

REPO = Path(__file__).resolve().parents[1]
MOUNTED = REPO / "examples" / "double_reduction" / "helical_mounted.toml"
C_MIN = 60e-6  # m, the smallest journal clearance of the file (in_a, in_b)
HOSTS = Path(__file__).resolve().parent / "hosts"


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path / "results.csv", newline="") as f:
        reader = csv.reader(f)
        head = next(reader)
        return head, np.array([[float(v) for v in row] for row in reader])


@pytest.fixture(scope="module")
def mounted_ssp() -> Path:
    return system_ssp_path(MOUNTED)


def test_the_file_is_a_helical_double_reduction_on_a_shared_housing_and_a_single_pedestal():
    system = load_system(MOUNTED)
    assert [m.helix_angle > 0 for m in system.meshes] == [True, True]
    on = {m.name: [b.name for b in system.bearings if b.mount == m.name] for m in system.mounts}
    assert on == {"housing": ["in_a", "mid_a", "out_a"], "pedestal": ["in_b"]}
    assert {b.model for b in system.bearings if b.mount} == {"short", "finite", "spring"}


def test_a_helical_double_reduction_on_mounts_through_its_fmus_equals_its_monolithic_run(
    mounted_ssp, tmp_path
):
    """4 periods of the fastest mesh, Newton coupling: the same results.csv columns
    (the pedestals' <mount>_x … _vy included); every journal (relative to its
    pedestal), pedestal and transmission error within 1e-6 C (C = 60 um); forces
    within 1e-5 of their largest value. (Measured: 5e-8 C at most.)"""
    with zipfile.ZipFile(mounted_ssp) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    for port in ("housing_x", "housing_vy", "pedestal_y"):
        assert f'<ssd:Connector name="{port}" kind="output">' in ssd
    cosim = simulate_system_ssp(mounted_ssp, tmp_path / "cosim", coupling="newton", periods=4)
    mono = simulate_system(MOUNTED, tmp_path / "mono", periods=4)
    head, a = _rows(tmp_path / "cosim")
    head_m, b = _rows(tmp_path / "mono")
    assert head == head_m and a.shape == b.shape == (4 * 32 + 1, len(head))
    assert head[-8:] == [f"{m}_{f}" for m in ("housing", "pedestal")
                         for f in ("x", "y", "vx", "vy")]  # fmt: skip
    assert np.ptp(b[:, head.index("housing_x")]) > 1e-3 * C_MIN  # the housing does move (0.4 um)
    for j, name in enumerate(head):
        diff = np.max(np.abs(a[:, j] - b[:, j]))
        if name.endswith(("_x", "_y", "_transmission_error")):
            assert diff < 1e-6 * C_MIN, name
        elif name.endswith(("_Fx", "_Fy", "_force")):
            assert diff < 1e-5 * np.max(np.abs(b[:, j])), name
    assert cosim["coupling"] == "newton" and cosim["steps"] == mono["steps"] == 128
    for mount in ("housing", "pedestal"):
        for key in ("displacement_p2p_m", "ground_force_p2p_N"):
            assert cosim["by_mount"][mount][key] == pytest.approx(
                mono["by_mount"][mount][key], rel=1e-5
            )


def test_each_pedestal_through_the_fmus_obeys_its_equation_of_motion_under_the_bearing_forces(
    mounted_ssp, tmp_path
):
    """damping_ratio = 0 set in the archive's structure.ssv (so no modal damping couples
    a pedestal to the shafts): m a + c v + k x = −Σ F over the bearings it carries, F
    the film forces of the bearing FMUs (the spring bearing's −K q − C q̇) on the
    journals, x, v the structure FMU's pedestal outputs. Newmark's average
    acceleration gives it between two steps: m (v₁ − v₀)/h + (c v + k x + ΣF) averaged.
    The residual stays below 1e-5 of max |k x| (measured 1e-6); the inertia term is
    8 % to 23 % of it, so a wrong sign or a lost factor 2 anywhere fails."""
    from cosim.io.ssp_pack import pack_ssp

    src = tmp_path / "src"
    with zipfile.ZipFile(mounted_ssp) as zf:
        zf.extractall(src)
    ssv = src / "resources" / "structure.ssv"
    text = ssv.read_text()
    damped = '"structure.damping_ratio"><ssv:Real value="0.03"/>'
    assert damped in text
    ssv.write_text(text.replace(damped, damped.replace("0.03", "0.0")))
    ssp = pack_ssp(src / "SystemStructure.ssd", src / "resources", tmp_path / "undamped.ssp",
                   [ssv, src / "resources" / "bearings.ssv"])  # fmt: skip
    simulate_system_ssp(ssp, tmp_path / "run", periods=2)
    head, rows = _rows(tmp_path / "run")

    def col(name: str) -> np.ndarray:
        return rows[:, head.index(name)]

    def mid(z: np.ndarray) -> np.ndarray:
        return 0.5 * (z[1:] + z[:-1])

    h = col("time")[1] - col("time")[0]
    system = load_system(MOUNTED)
    for mount in system.mounts:
        carried = [b.name for b in system.bearings if b.mount == mount.name]
        for j, axis in enumerate("xy"):
            x, v = col(f"{mount.name}_{axis}"), col(f"{mount.name}_v{axis}")
            force = sum(col(f"{b}_F{axis}") for b in carried)
            k, c = mount.stiffness[j], mount.damping[j]
            scale = np.max(np.abs(k * x))
            assert abs(k * x[0] + force[0]) < 1e-9 * scale  # the static state, at rest
            inertia = mount.mass * np.diff(v) / h
            residual = inertia + c * mid(v) + k * mid(x) + mid(force)
            assert np.max(np.abs(residual)) < 1e-5 * scale, (mount.name, axis)
            assert np.max(np.abs(inertia)) > 0.05 * scale  # (the check has teeth)


def test_omsimulator_runs_the_mounted_ssp_and_records_the_pedestals_as_the_explicit_coupling(
    mounted_ssp, tmp_path
):
    """OMSimulator (its own SSP loader and fixed-step master) on 32 steps: every journal
    and both pedestals' x, y equal `cosim run --coupling explicit` on the same archive
    to 1e-9 C (its CSV keeps 12 digits; measured: identical to them)."""
    from cosim.physics.system.model import SystemModel

    folder = tool("omsimulator")
    model = SystemModel(load_system(MOUNTED))
    h = model.time_step
    result = tmp_path / "oms.csv"
    done = subprocess.run(
        [sys.executable, str(HOSTS / "oms_run.py"), "api", str(folder), str(mounted_ssp),
         repr(32 * h), repr(h), str(result)],
        capture_output=True, text=True, env=dict(os.environ), cwd=tmp_path, timeout=600,
    )  # fmt: skip
    if done.returncode == 3:
        pytest.skip(done.stderr.strip().splitlines()[-1])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    with open(result, newline="") as f:
        theirs = list(csv.DictReader(f))[-1]
    simulate_system_ssp(mounted_ssp, tmp_path / "explicit", coupling="explicit", periods=1)
    with open(tmp_path / "explicit" / "results.csv", newline="") as f:
        ours = list(csv.DictReader(f))[-1]
    assert float(theirs["time"]) == pytest.approx(float(ours["time"]), rel=1e-12)
    prefix = f"{model.system.name}.structure."
    names = [*model.bearing_names, *model.mount_names]
    assert model.mount_names == ["housing", "pedestal"]
    for name in names:
        for q in "xy":
            got = float(theirs[f"{prefix}{name}_{q}"])
            assert abs(got - float(ours[f"{name}_{q}"])) < 1e-9 * C_MIN, (name, q)


def test_build_refuses_a_mount_named_like_a_bearing_before_building_anything(tmp_path):
    """Both would declare the structure outputs <name>_x, _y."""
    from cosim.errors import InputError
    from cosim.fmi.system_build import build_system

    bad = tmp_path / "clash.toml"
    bad.write_text(MOUNTED.read_text().replace('"pedestal"', '"in_b"'))
    with pytest.raises(InputError, match=r"\[\[mounts\]\] name = 'in_b' is also a \[\[bearings"):
        build_system(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()
