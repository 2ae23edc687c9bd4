"""Per-step recording of a run and its summary figures (DESIGN §6).

The recorder streams every accepted step to ``results.csv`` and keeps only
what the summary needs (running maxima and a one-revolution ring buffer), so
memory does not grow with the run length.

Summary definitions:

- ``dynamic_factor`` R: max mesh force over the second half of the run (after
  the start-up transient) / max quasi-static mesh force over a mesh period.
- ``bearing_force_p2p`` and ``bearing_force_max``: peak-to-peak and maximum of
  the film force norm |F_b| (N) over the last pinion revolution.
- ``eps_max``: the largest eccentricity ratio reached in each bearing.
- ``steps``: time steps taken (the t = 0 row of results.csv is not a step);
  ``coupling_iterations_mean`` is per step taken.

Figures a run cannot give are null, not 0: no row at all (a failure before
t = 0) gives null ``eps_max`` and ``bearing_force_max``; no step taken, a null
``bearing_force_p2p`` (a peak-to-peak needs more than one instant).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from cosim.io.results import ResultsWriter, result_columns, write_json_atomic

N_BEARINGS = 4


class RunRecorder:
    """Collects the steps of one run.

    Args:
        out_dir: output folder (created).
        steps: number of time steps planned.
        steps_per_revolution: steps in one pinion revolution (ring buffer size).
        clearances: radial clearance of each bearing (m), for ε (a spring bearing: nan).
        static_mesh_force_max: max quasi-static mesh force (N), for R; one per mesh.
        bearing_names, mesh_names: a system file's names (default: the paper's four
            bearings b1..b4 and one mesh); given, the summary also holds the figures
            keyed by name (``by_bearing``, ``dynamic_factor_by_mesh``).
    """

    def __init__(
        self,
        out_dir: Path,
        steps: int,
        steps_per_revolution: int,
        clearances: np.ndarray,
        static_mesh_force_max,
        bearing_names=None,
        mesh_names=None,
        mount_names=None,
        mount_ground=None,
        drive: bool = False,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.names = (bearing_names, mesh_names, mount_names)
        self.nb = N_BEARINGS if bearing_names is None else len(bearing_names)
        self.nm = 1 if mesh_names is None else len(mesh_names)
        self.n_mounts = len(mount_names or ())
        self._meshes = slice(1 + 6 * self.nb, 1 + 6 * self.nb + 2 * self.nm)
        self._mounts = slice(self._meshes.stop, self._meshes.stop + 4 * self.n_mounts)
        #: a run on a speed profile records the driving shaft's speed, drive_speed (rad/s)
        self.drive = drive
        #: per mount (kx, ky, cx, cy) to ground, for the force it transmits
        self._ground = None if mount_ground is None else np.asarray(mount_ground, float)
        self.writer = ResultsWriter(
            self.out_dir / "results.csv",
            result_columns(bearing_names, mesh_names, mount_names)
            + (["drive_speed"] if drive else []),
            on_block=self._digest,
        )
        self.steps = steps
        self.window = max(1, min(steps, steps_per_revolution))
        self.clearances = np.asarray(clearances, dtype=float)
        self._static_max = np.atleast_1d(np.asarray(static_mesh_force_max, dtype=float))
        self.static_mesh_force_max = float(self._static_max[0])
        self._ring = np.zeros((self.window, self.nb))
        self._mount_ring = np.zeros((self.window, self.n_mounts, 4))  # x y vx vy
        self._count = 0  # rows recorded (the t = 0 row, then one per step)
        self._digested = 0  # steps whose rows went through _digest
        self.eps_max = np.zeros(self.nb)
        self.mesh_force_max = 0.0
        self._mesh_max = np.zeros(self.nm)
        self.iterations_sum = 0
        self.iterations_max = 0
        self._start = time.perf_counter()

    def record(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        force: np.ndarray,
        mesh_force: float,
        transmission_error: float,
        iterations: int,
        mount_position=None,
        mount_velocity=None,
        drive_speed: float | None = None,
    ) -> None:
        """One accepted step: journal positions q (m), velocities (m/s) and
        film forces (N), each shape (nb, 2); mesh force (N) and TE (m), one per mesh;
        the pedestals' displacement (m) and velocity (m/s), (mounts, 2), if any; the
        driving shaft's speed (rad/s) when the recorder has ``drive``."""
        row = self.writer.next_row()
        row[0] = t
        block = row[1 : 1 + 6 * self.nb].reshape(self.nb, 6)  # x y vx vy Fx Fy
        block[:, 0:2] = q
        block[:, 2:4] = qdot
        block[:, 4:6] = force
        meshes = row[self._meshes]
        meshes[0::2] = mesh_force
        meshes[1::2] = transmission_error
        if self.n_mounts:
            mounts = row[self._mounts].reshape(self.n_mounts, 4)  # x y vx vy
            mounts[:, 0:2] = mount_position
            mounts[:, 2:4] = mount_velocity
        if self.drive:
            row[-1] = drive_speed
        self.writer.commit_row()
        self._count += 1
        self.iterations_sum += iterations
        if iterations > self.iterations_max:
            self.iterations_max = iterations

    def _digest(self, rows: np.ndarray) -> None:
        """Summary figures of a block of written rows (called before it is written)."""
        first = self._digested  # step index of rows[0]
        self._digested += len(rows)
        block = rows[:, 1 : 1 + 6 * self.nb].reshape(len(rows), self.nb, 6)
        eps = np.hypot(block[:, :, 0], block[:, :, 1]) / self.clearances
        np.maximum(self.eps_max, eps.max(axis=0), out=self.eps_max)  # nan: a spring bearing
        norms = np.hypot(block[:, :, 4], block[:, :, 5])[-self.window :]
        index = first + len(rows) - len(norms) + np.arange(len(norms))
        self._ring[index % self.window] = norms
        if self.n_mounts:
            tail = rows[-len(norms) :, self._mounts]
            self._mount_ring[index % self.window] = tail.reshape(len(norms), self.n_mounts, 4)
        # R from the second half of the run (after the start-up transient):
        # the step numbered k (1-based) counts when k > steps // 2
        late = np.arange(first + 1, first + len(rows) + 1) > self.steps // 2
        if late.any():
            late_max = rows[late, self._meshes][:, 0::2].max(axis=0)
            np.maximum(self._mesh_max, late_max, out=self._mesh_max)
            self.mesh_force_max = float(self._mesh_max[0])

    def record_outputs(self, out) -> None:
        """Record a :class:`cosim.physics.dynamics.StepOutputs`."""
        self.record(
            out.time, out.position, out.velocity, out.bearing_force,
            out.mesh_force, out.transmission_error, out.iterations,
            getattr(out, "mount_position", None), getattr(out, "mount_velocity", None),
            getattr(out, "drive_speed", None),
        )  # fmt: skip

    def _mount_figures(self, ring) -> dict:
        """Per mount over the last revolution: the pedestal's peak-to-peak displacement
        [x, y] (m) and, with ``mount_ground``, of the force its springs and dashpots
        pass to ground, k·x + c·v [x, y] (N)."""
        out = {}
        for k, name in enumerate(self.names[2] or ()):
            fig = {"displacement_p2p_m": None, "ground_force_p2p_N": None}
            if ring is not None:
                x = ring[:, k, 0:2]
                fig["displacement_p2p_m"] = np.ptp(x, axis=0).tolist()
                if self._ground is not None:
                    g = self._ground[k]
                    force = g[0:2] * x + g[2:4] * ring[:, k, 2:4]
                    fig["ground_force_p2p_N"] = np.ptp(force, axis=0).tolist()
            out[name] = fig
        return out

    @property
    def steps_done(self) -> int:
        """Time steps taken (rows after the t = 0 row)."""
        return max(self._count - 1, 0)

    def summary(self, status: str = "ok", **extra) -> dict:
        """The summary dict; also closes results.csv and writes summary.json atomically."""
        self.writer.close()  # digests the last rows
        n = min(self._count, self.window)
        ring = self._ring[:n]
        taken = self.steps_done
        data = {
            "status": status,
            "dynamic_factor": self.mesh_force_max / self.static_mesh_force_max
            if self._count > self.steps // 2
            else None,
            "bearing_force_p2p": (ring.max(axis=0) - ring.min(axis=0)).tolist() if taken else None,
            "bearing_force_max": ring.max(axis=0).tolist() if n else None,
            "eps_max": [
                None if math.isnan(c) else e
                for e, c in zip(self.eps_max.tolist(), self.clearances.tolist(), strict=True)
            ]
            if self._count
            else None,  # fmt: skip
            "static_mesh_force_max": self.static_mesh_force_max,
            "steps": taken,
            "coupling_iterations_mean": self.iterations_sum / taken if taken else None,
            "coupling_iterations_max": self.iterations_max,
            "wall_time_s": time.perf_counter() - self._start,
        }
        bearing_names, mesh_names, _ = self.names
        if bearing_names is not None:
            data["bearings"] = list(bearing_names)
            data["by_bearing"] = {
                name: {
                    key: (data[key][b] if data[key] is not None else None)
                    for key in ("eps_max", "bearing_force_p2p", "bearing_force_max")
                }
                for b, name in enumerate(bearing_names)
            }
        if self.n_mounts:
            data["by_mount"] = self._mount_figures(self._mount_ring[:n] if taken else None)
        if mesh_names is not None:
            r = (
                (self._mesh_max / self._static_max).tolist()
                if self._count > self.steps // 2
                else None
            )
            data["meshes"] = list(mesh_names)
            data["dynamic_factor_by_mesh"] = (
                dict(zip(mesh_names, r, strict=True)) if r is not None else None
            )
            data["static_mesh_force_max_by_mesh"] = dict(
                zip(mesh_names, self._static_max.tolist(), strict=True)
            )
            if r is not None:
                data["dynamic_factor"] = max(r)
        data.update(extra)
        write_json_atomic(self.out_dir / "summary.json", data)
        return data
