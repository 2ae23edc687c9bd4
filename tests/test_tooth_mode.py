"""The paper report's "major tooth critical frequency" is the damped tooth mode that
``cosim model --campbell`` finds (issue 22, item 4; docs/guide/campbell.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.analysis.campbell import energy_shares
from cosim.analysis.observations import tooth_mode
from cosim.analysis.paper import PaperPlan, _reference_params

SPEED = 1020.0  # rad/s: where the paper sweep's R peaks (docs/guide/campbell.md)


@pytest.fixture(scope="module")
def campbell_json():
    """``cosim model --campbell 1020:1060:40 --json`` of the paper's system."""
    import contextlib
    import io

    from cosim.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["model", "--campbell", f"{SPEED:g}:1060:40", "--json"]) == 0
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def report_mode():
    """The tooth mode the paper report compares its R maximum with, at SPEED."""
    plan = PaperPlan()
    return tooth_mode(_reference_params(plan, plan.viscosity).with_(speed=SPEED))


def physical_tooth_mode(params) -> tuple[float, float, float]:
    """The reference: the damped tooth mode from the physical-coordinates state-space
    form ż = [[0, I], [−M⁻¹K, −M⁻¹C]] z of ``linearised_system()`` (no modal basis),
    solved with its eigenvectors; the tooth mode is the underdamped one of largest
    mesh strain-energy share. (frequency Hz, damping ratio, mesh share)."""
    import scipy.linalg
    from threadpoolctl import threadpool_limits

    from cosim.physics.structure import GearShaftModel

    model = GearShaftModel(params)
    m, c, k = model.linearised_system()
    n = m.shape[0]
    with threadpool_limits(limits=1, user_api="blas"):
        lu = scipy.linalg.lu_factor(m)
        lower = [-scipy.linalg.lu_solve(lu, k), -scipy.linalg.lu_solve(lu, c)]
        lam, vec = np.linalg.eig(np.block([[np.zeros((n, n)), np.eye(n)], lower]))
    keep = np.flatnonzero(lam.imag > 0)
    shares = energy_shares(model, vec[:n, keep])["mesh"]
    best = int(np.argmax(shares))
    lam_t = lam[keep[best]]
    return lam_t.imag / (2 * math.pi), -lam_t.real / abs(lam_t), shares[best]


def test_report_tooth_mode_is_the_physical_state_space_eigenproblems(report_mode):
    """The report's tooth mode (cosim.physics' damped_modes on the modal basis) against
    the physical-coordinates eigenproblem solved independently here: same frequency,
    damping ratio and mesh share (a modal-basis transform error, a missing Φ or a
    wrong sign of C would move them by far more)."""
    plan = PaperPlan()
    f, zeta, share = physical_tooth_mode(_reference_params(plan, plan.viscosity).with_(speed=SPEED))
    assert report_mode.frequency == pytest.approx(f, rel=1e-9)
    assert report_mode.damping_ratio == pytest.approx(zeta, rel=1e-6)
    assert report_mode.mesh_share == pytest.approx(share, rel=1e-6)


def test_report_mesh_mode_is_campbells_damped_tooth_mode(campbell_json, report_mode):
    """The report's tooth mode against ``cosim model --campbell``'s with MAC tracking
    and line-averaged mesh shares: same mode."""
    line = campbell_json["modes"][campbell_json["mesh_mode"] - 1]
    assert report_mode.frequency == pytest.approx(line["frequency_hz"][0], rel=1e-9)
    assert report_mode.damping_ratio == pytest.approx(line["damping_ratio"][0], rel=1e-6)
    assert report_mode.mesh_share == pytest.approx(line["energy_shares"]["mesh"][0], rel=1e-6)
    # not the undamped mode on the bearings' symmetric stiffness (about 3.4 kHz), which
    # the film damping does not allow: more than 20 % apart
    assert report_mode.frequency > 1.2 * report_mode.undamped


def test_critical_speed_of_the_verdict_is_campbells_crossing(campbell_json, report_mode):
    """2π f / z₁ with f at the R peak's speed lies within 0.2 % of where Campbell's
    tooth line crosses the mesh order (1×, 26×): the tooth mode moves little with
    speed (a wrong mode, the 3.4 kHz one, would be 20 % off)."""
    mode = campbell_json["mesh_mode"]
    cross = [
        c for c in campbell_json["critical_speeds"]
        if c["mode"] == mode and c["order"].startswith("mesh 1x")
    ]  # fmt: skip
    assert len(cross) == 1
    critical = 2 * math.pi * report_mode.frequency / 26
    assert critical == pytest.approx(cross[0]["speed_rad_s"], rel=2e-3)
