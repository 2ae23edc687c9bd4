"""The paper's case, helical and mounted (issue 20, item 3): a section of ``cosim paper``.

The paper's system (``src/cosim/systems/paper.toml``) is changed in code into
variants and each is run monolithically at the paper's point (700 rad/s,
200 N m):

- ``spur``: the file as shipped;
- ``helical``: the same *transverse* geometry (transverse module m_t and pressure
  angle α_t, tip and root radii, centre distance, hence the same ε_α) with the helix
  angle of ε_β = b sin β / (π m_n) = 1, i.e. tan β = π m_t / b; the file's normal
  values follow: m_n = m_t cos β, tan α_n = tan α_t cos β, addendum, dedendum and
  profile shifts (in units of m_n) divided by cos β;
- ``spur_mounted`` / ``helical_mounted``: the same on flexible mounts, each bearing on
  its own pedestal (:class:`MountChoice`).

The helical pair's axial force tilts the gear (F_a · r_2 ≈ 380 N m over a 0.16 m span)
beyond what the paper's short bearings carry (docs/guide/helical-gears.md, "Limits"),
so every variant also runs on *linearised* bearings: spring bearings whose 2×2
stiffness and damping are the paper's films' 8 coefficients at the spur pair's static
state (the paper's linear theory, frozen so that all variants share the same bearings).
A variant whose static state or run is refused is a row with the reason, computed from
the attempt.

Figures per run (:func:`measure`):

- R: the run summary's dynamic factor (max mesh force over the second half of the
  run / max quasi-static mesh force), as in the paper report;
- per bearing, the peak-to-peak of |F| over the last gear revolution (the paper
  report's Figs. 7–9 window);
- per bearing, the force it passes to ground at the mesh frequency f_m = z1 Ω / 2π:
  the amplitude √(|F̂x|² + |F̂y|²) of the Fourier coefficients at f_m over the last gear
  revolution (z2 whole mesh periods, periodic Hann window:
  :func:`cosim.analysis.spectra.line_amplitude`). On rigid ground that is the bearing
  force; on a pedestal it is the pedestal's spring and dashpot force k·x + c·v (the
  bearing force minus the pedestal's inertia force). ``total`` is the amplitude of the
  vector sum over the four bearings (complex coefficients added), what the ground as
  one body receives.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

from cosim.analysis.spectra import line_amplitude
from cosim.systems import PAPER

SECTION_DIR = "helical_mounts"

#: the variants, in table order: (name, gear, bearings, mounted)
VARIANTS: tuple[tuple[str, str, str, bool], ...] = (
    ("spur", "spur", "film", False),
    ("spur_mounted", "spur", "film", True),
    ("helical", "helical", "film", False),
    ("helical_mounted", "helical", "film", True),
    ("spur_lin", "spur", "linearised", False),
    ("spur_lin_mounted", "spur", "linearised", True),
    ("helical_lin", "helical", "linearised", False),
    ("helical_lin_mounted", "helical", "linearised", True),
)


@dataclass(frozen=True)
class MountChoice:
    """One pedestal per bearing, the same in x and y: a housing's share ``mass`` (kg) on
    a spring tuned so that its natural frequency on its own, √(k/m)/2π, is
    ``frequency_ratio`` × the mesh frequency at the paper's point (near but not at it:
    housing modes of gearboxes of this size lie in the low kHz), and a dashpot of
    ``damping_ratio`` of its critical damping, c = 2 ζ √(k m)."""

    mass: float = 20.0
    frequency_ratio: float = 0.8
    damping_ratio: float = 0.02

    def stiffness(self, mesh_frequency_hz: float) -> float:
        """k = m (2π r f_m)² (N/m)."""
        return self.mass * (2 * math.pi * self.frequency_ratio * mesh_frequency_hz) ** 2

    def damping(self, mesh_frequency_hz: float) -> float:
        """c = 2 ζ √(k m) (N s/m)."""
        return 2 * self.damping_ratio * math.sqrt(self.stiffness(mesh_frequency_hz) * self.mass)


def paper_data() -> dict:
    """The paper's system file as a plain dict (TOML tables)."""
    with open(PAPER, "rb") as f:
        return tomllib.load(f)


def mesh_frequency_hz(data: dict) -> float:
    """f_m = z1 Ω / 2π (Hz) of the (single) mesh at the file's drive speed."""
    return data["meshes"][0]["teeth"][0] * data["drive"]["speed"] / (2 * math.pi)


def helical_mesh(mesh: dict, overlap_ratio: float = 1.0) -> dict:
    """A copy of a spur mesh table made helical with the same transverse geometry and
    overlap ratio ``overlap_ratio`` over the common face width b: tan β = ε_β π m_t / b
    (from ε_β = b sin β / (π m_n) with m_n = m_t cos β); the file's ``module`` and
    ``pressure_angle`` become the normal ones, m_n = m_t cos β and
    tan α_n = tan α_t cos β (degrees), and the addendum, dedendum and profile shifts,
    given in units of m_n, are divided by cos β so that every radius (and the default
    centre distance (z1 + z2) m_t / 2 + (x1 + x2) m_n) stays what it was."""
    if mesh.get("helix_angle", 0.0):
        raise ValueError(f"mesh {mesh.get('name')!r} is already helical")
    m_t = mesh["module"]
    b = min(mesh["face_widths"])
    beta = math.atan(overlap_ratio * math.pi * m_t / b)
    c = math.cos(beta)
    out = dict(mesh)
    out["helix_angle"] = math.degrees(beta)
    out["hand"] = "right"
    out["module"] = m_t * c
    out["pressure_angle"] = math.degrees(
        math.atan(math.tan(math.radians(mesh["pressure_angle"])) * c)
    )
    out["addendum"] = mesh.get("addendum", 1.0) / c
    out["dedendum"] = mesh.get("dedendum", 1.25) / c
    out["profile_shifts"] = [x / c for x in mesh.get("profile_shifts", [0.0, 0.0])]
    return out


def with_mounts(data: dict, choice: MountChoice, mesh_hz: float) -> dict:
    """A copy of ``data`` with each bearing on its own pedestal ``h_<bearing>``."""
    out = dict(data)
    k, c = choice.stiffness(mesh_hz), choice.damping(mesh_hz)
    out["bearings"] = [dict(b, mount=f"h_{b['name']}") for b in data["bearings"]]
    out["mounts"] = [
        {"name": f"h_{b['name']}", "mass": choice.mass, "stiffness": [k, k], "damping": [c, c]}
        for b in data["bearings"]
    ]
    return out


def linearised_bearings(data: dict) -> dict:
    """A copy of ``data`` whose film bearings are spring bearings with the films'
    stiffness and damping coefficients (N/m, N s/m, 2×2) at ``data``'s static state."""
    from cosim.physics.system import parse_system
    from cosim.physics.system.model import SystemModel

    model = SystemModel(parse_system(data, source=str(PAPER), path=PAPER))
    out = dict(data)
    bearings = []
    for b, st in zip(data["bearings"], model.static.bearing_static, strict=True):
        spring = {k: v for k, v in b.items() if k in ("name", "shaft", "z", "axial_stiffness")}
        spring["model"] = "spring"
        spring["stiffness"] = np.asarray(st.K, float).tolist()
        spring["damping"] = np.asarray(st.C, float).tolist()
        if "mount" in b:
            spring["mount"] = b["mount"]
        bearings.append(spring)
    out["bearings"] = bearings
    return out


def with_elements(data: dict, elements: int | None) -> dict:
    """A copy with ``elements`` Timoshenko elements per shaft section (None: as given)."""
    if elements is None:
        return data
    out = dict(data)
    out["shafts"] = [
        dict(s, sections=[dict(sec, elements=elements) for sec in s["sections"]])
        for s in data["shafts"]
    ]
    return out


def variant_data(
    choice: MountChoice | None = None, elements: int | None = None, base: dict | None = None
) -> dict[str, dict]:
    """{variant name: system-file dict} for every entry of :data:`VARIANTS`."""
    choice = choice or MountChoice()
    spur = with_elements(base or paper_data(), elements)
    f_m = mesh_frequency_hz(spur)
    helical = dict(spur, meshes=[helical_mesh(spur["meshes"][0])])
    gears = {"spur": spur, "helical": helical}
    lin = linearised_bearings(spur)  # the spur pair's static state, for every variant
    out = {}
    for name, gear, bearings, mounted in VARIANTS:
        d = dict(gears[gear], name=f"paper_{name}")
        if bearings == "linearised":
            d["bearings"] = lin["bearings"]
        if mounted:
            d = with_mounts(d, choice, f_m)
        out[name] = d
    return out


def at_point(data: dict, speed: float, torque: float, viscosity: float, unbalance: float) -> dict:
    """A copy of the paper's file at another point: drive speed (rad/s) and torque (N m),
    the films' viscosity (Pa s) and the unbalance m·e = (shaft + wheel mass) × ``unbalance``
    (m), scaled from the file's 0.5 mm (paper eq. 12)."""
    scale = unbalance / PAPER_UNBALANCE
    out = dict(data, drive=dict(data["drive"], speed=speed, torque=torque))
    out["bearings"] = [
        dict(b, viscosity=viscosity) if "viscosity" in b else b for b in data["bearings"]
    ]
    out["wheels"] = [dict(w, unbalance=w.get("unbalance", 0.0) * scale) for w in data["wheels"]]
    return out


#: the unbalance eccentricity of paper.toml's wheels (m): (shaft + wheel mass) × 0.5 mm
PAPER_UNBALANCE = 0.5e-3


# ---------------------------------------------------------------------------- runs


def _same_json(a, b) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def run_variant(data: dict, run_dir: Path, periods: int) -> dict:
    """Run one variant monolithically in ``run_dir`` (results.csv, summary.json) unless
    the same file and periods already ran there. Returns {"status", "reason"}; a
    variant the model refuses (bad static state, a journal at its wall) is "failed"
    with the message, recorded in ``run_dir/outcome.json``."""
    from cosim.errors import CosimError
    from cosim.monolithic import simulate_system
    from cosim.physics.system import parse_system

    run_dir = Path(run_dir)
    stamp = {"system": data, "periods": periods}
    outcome_path = run_dir / "outcome.json"
    if outcome_path.exists():
        old = json.loads(outcome_path.read_text(encoding="utf-8"))
        if _same_json(old.get("stamp"), stamp) and (
            old["status"] != "ok" or (run_dir / "results.csv").exists()
        ):
            return {"status": old["status"], "reason": old.get("reason", "")}
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        system = parse_system(data, source=f"{data['name']} (built from {PAPER.name})")
        simulate_system(system, run_dir, periods=periods)
        out = {"status": "ok", "reason": ""}
    except (CosimError, ArithmeticError, ValueError) as err:  # refused by the model
        out = {"status": "failed", "reason": f"{type(err).__name__}: {err}"}
    (run_dir / "outcome.json").write_text(
        json.dumps(dict(out, stamp=stamp), indent=1), encoding="utf-8"
    )
    return out


def section_data(plan, elements: int | None = None, choice: MountChoice | None = None):
    """{variant: system dict} at the reference point of ``plan`` (a
    :class:`~cosim.analysis.paper.PaperPlan`): its speed, torque, viscosity, unbalance."""
    base = at_point(
        paper_data(), plan.speed_ref, plan.torque_ref, plan.viscosity, plan.unbalance_ref
    )
    return variant_data(choice, elements, base)


def too_short(plan) -> str | None:
    """Why ``plan``'s runs are too short for the section (None: long enough): its
    figures need the last gear revolution, z2 mesh periods, in the run."""
    z2 = paper_data()["meshes"][0]["teeth"][1]
    if plan.periods < z2:
        return (
            f"runs of {plan.periods} mesh periods are shorter than one gear revolution "
            f"({z2} mesh periods), the window of the section's figures"
        )
    return None


def run_section(out_dir: Path, plan, client=None, elements: int | None = None) -> dict:
    """Run every variant in ``out_dir/helical_mounts/<variant>/`` (on ``client`` when
    given, else here). Returns {variant: {"status", "reason"}}."""
    if too_short(plan):
        return {}
    variants = section_data(plan, elements)
    root = Path(out_dir) / SECTION_DIR
    args = [(d, root / name, plan.periods) for name, d in variants.items()]
    if client is None:
        done = [run_variant(*a) for a in args]
    else:
        done = client.gather([client.submit(run_variant, *a, pure=False) for a in args])
    return dict(zip(variants, done, strict=True))


# ---------------------------------------------------------------------- measuring


def measure(run_dir: Path, data: dict) -> dict:
    """The section's figures of one finished run (see the module docstring): R,
    ``p2p_N`` {bearing: peak-to-peak |F| over the last gear revolution},
    ``ground_mesh_N`` {bearing: mesh-frequency amplitude of the force to ground, and
    "total"}, ``mesh_hz``, ``window_periods`` and the pedestals' mesh-frequency
    displacement amplitude ``pedestal_mesh_um`` (mounted variants)."""
    from cosim.io.results import read_results

    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    res = read_results(run_dir / "results.csv")
    mesh = data["meshes"][0]
    z1, z2 = mesh["teeth"]
    spp = data.get("solver", {}).get("steps_per_mesh_period", 32)
    f_m = mesh_frequency_hz(data)
    n = len(res["time"])
    window = min(z2 * spp, n - 1)  # the last gear revolution, whole mesh periods
    whole = (window // spp) * spp
    t = res["time"][n - whole :]
    mounts = {m["name"]: m for m in data.get("mounts", [])}
    p2p, ground, pedestal = {}, {}, {}
    total = np.zeros(2, complex)
    for b in data["bearings"]:
        name = b["name"]
        fx, fy = res[f"{name}_Fx"], res[f"{name}_Fy"]
        norm = np.hypot(fx[n - window - 1 :], fy[n - window - 1 :])
        p2p[name] = float(norm.max() - norm.min())
        if b.get("mount"):
            m = mounts[b["mount"]]
            k, c = np.asarray(m["stiffness"]), np.asarray(m.get("damping", [0.0, 0.0]))
            cols = [res[f"{m['name']}_{q}"][n - whole :] for q in ("x", "y", "vx", "vy")]
            x, v = np.column_stack(cols[:2]), np.column_stack(cols[2:])
            force = k * x + c * v  # what the pedestal's springs and dashpots pass to ground
            pedestal[name] = float(np.linalg.norm(line_amplitude(t, x, f_m)) * 1e6)
        else:
            force = -np.column_stack([fx[n - whole :], fy[n - whole :]])  # ground gets −F
        line = line_amplitude(t, force, f_m)
        total += line
        ground[name] = float(np.linalg.norm(line))
    ground["total"] = float(np.linalg.norm(total))
    out = {
        "R": summary.get("dynamic_factor"),
        "p2p_N": p2p,
        "ground_mesh_N": ground,
        "mesh_hz": f_m,
        "window_periods": whole // spp,
        "pedestal_mesh_um": pedestal or None,
    }
    return out


def gear_pair(mesh: dict):
    """The :class:`~cosim.physics.gear.SpurGearPair` of a mesh table at its nominal
    (reference) centre distance: the closed-form contact ratios of the file's gears."""
    from cosim.physics.gear import SpurGearPair

    return SpurGearPair(
        teeth_pinion=mesh["teeth"][0], teeth_gear=mesh["teeth"][1], module=mesh["module"],
        pressure_angle=math.radians(mesh["pressure_angle"]),
        face_width_pinion=mesh["face_widths"][0], face_width_gear=mesh["face_widths"][1],
        profile_shift_pinion=mesh.get("profile_shifts", [0.0, 0.0])[0],
        profile_shift_gear=mesh.get("profile_shifts", [0.0, 0.0])[1],
        addendum_coefficient=mesh.get("addendum", 1.0),
        dedendum_coefficient=mesh.get("dedendum", 1.25),
        centre_distance=mesh.get("centre_distance"),
        helix_angle=math.radians(mesh.get("helix_angle", 0.0)), hand=mesh.get("hand", "right"),
    )  # fmt: skip


def geometry(mesh: dict) -> dict:
    """Helix angle (deg), normal and transverse module (m) and pressure angle (deg),
    centre distance (m) and the contact ratios of a mesh table (nominal geometry)."""
    p = gear_pair(mesh)
    return {
        "helix_angle_deg": math.degrees(p.helix_angle),
        "normal_module_m": p.module,
        "transverse_module_m": p.transverse_module,
        "normal_pressure_angle_deg": math.degrees(p.pressure_angle),
        "transverse_pressure_angle_deg": math.degrees(p.transverse_pressure_angle),
        "centre_distance_m": p.centre_distance,
        "face_width_m": p.face_width,
        "transverse_contact_ratio": p.contact_ratio,
        "overlap_ratio": p.overlap_ratio,
        "total_contact_ratio": p.total_contact_ratio,
    }


def section_numbers(out_dir: Path, plan, elements: int | None = None) -> dict:
    """The section's numbers from the runs in ``out_dir/helical_mounts/`` (report.json's
    ``helical_mounts``): per variant its kind, status and :func:`measure` figures, the
    two gears' geometry and the pedestal choice."""
    variants = section_data(plan, elements)
    root = Path(out_dir) / SECTION_DIR
    choice = MountChoice()
    f_m = mesh_frequency_hz(variants["spur"])
    out: dict = {
        "speed_rad_s": plan.speed_ref,
        "torque_Nm": plan.torque_ref,
        "periods": plan.periods,
        "mesh_hz": f_m,
        "geometry": {
            "spur": geometry(variants["spur"]["meshes"][0]),
            "helical": geometry(variants["helical"]["meshes"][0]),
        },
        "mounts": {
            "mass_kg": choice.mass,
            "stiffness_N_per_m": choice.stiffness(f_m),
            "damping_N_s_per_m": choice.damping(f_m),
            "natural_frequency_hz": choice.frequency_ratio * f_m,
            "damping_ratio": choice.damping_ratio,
        },
        "linearised_bearings": {
            b["name"]: {"stiffness_N_per_m": b["stiffness"], "damping_N_s_per_m": b["damping"]}
            for b in variants["spur_lin"]["bearings"]
        },
        "variants": {},
    }
    for name, gear, bearings, mounted in VARIANTS:
        d, run_dir = variants[name], root / name
        entry = {"gear": gear, "bearings": bearings, "mounted": mounted}
        path = run_dir / "outcome.json"
        if not path.exists():
            entry.update(status="missing", reason="not run")
        else:
            outcome = json.loads(path.read_text(encoding="utf-8"))
            stale = not _same_json(outcome.get("stamp", {}).get("system"), d)
            entry.update(status="stale" if stale else outcome["status"],
                         reason=outcome.get("reason", ""))  # fmt: skip
            if entry["status"] == "ok":
                entry.update(measure(run_dir, d))
        out["variants"][name] = entry
    return out


def _change(a: float | None, b: float | None, form: str = ".3f", unit: str = "") -> str:
    """'from a to b (±x %)'."""
    if a is None or b is None:
        return "not available (a run was refused, see the table)"
    return f"from {a:{form}}{unit} to {b:{form}}{unit} ({100 * (b - a) / a:+.0f} %)"


def _reference_check(out_dir: Path, plan, v: dict) -> list[str]:
    """The spur variants, built from paper.toml, against the sweep's reference runs
    (``SystemParameters``, the same point and periods) when ``out_dir/runs`` has them."""
    pairs = (("spur", "nonlinear"), ("spur_lin", "linear"))
    found = []
    for name, bearing in pairs:
        path = Path(out_dir) / "runs" / plan.reference(bearing).label() / "summary.json"
        if v[name]["status"] == "ok" and path.exists():
            ref = json.loads(path.read_text(encoding="utf-8"))["dynamic_factor"]
            found.append(f"{name} R = {v[name]['R']:.10f} against the {bearing} reference "
                         f"run's {ref:.10f}")  # fmt: skip
    if not found:
        return []
    return [
        "Cross-check: " + "; ".join(found) + " (the linearised springs differ from the "
        "linear film model in the static journal position only: K⁻¹·W instead of the "
        "film's equilibrium, which moves the operating centre distance).\n"
    ]


def plot_section(numbers: dict, path: Path) -> Path:
    """Bars per variant: R, peak-to-peak |F| per bearing, mesh-frequency force to
    ground per bearing and in total."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(numbers["variants"])
    v = numbers["variants"]
    ok = [n for n in names if v[n]["status"] == "ok"]
    bearings = list(v[ok[0]]["p2p_N"]) if ok else []
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    x = np.arange(len(names))
    r = [v[n]["R"] if n in ok else np.nan for n in names]
    axes[0].bar(x, r, color=["C0" if "spur" in n else "C1" for n in names])
    axes[0].axhline(1.0, color="k", lw=0.6)
    axes[0].set_ylabel("R (-)")
    axes[0].set_title("dynamic factor R")
    for ax, key, title, extra in (
        (axes[1], "p2p_N", "peak-to-peak |F|, last gear revolution", []),
        (axes[2], "ground_mesh_N", f"force to ground at f_m = {numbers['mesh_hz']:.0f} Hz",
         ["total"]),
    ):  # fmt: skip
        cols = bearings + extra
        width = 0.8 / max(len(cols), 1)
        for j, col in enumerate(cols):
            vals = [v[n][key][col] if n in ok else np.nan for n in names]
            ax.bar(x - 0.4 + (j + 0.5) * width, vals, width, label=col)
        ax.set_ylabel("N")
        ax.set_title(title)
        ax.set_ylim(top=ax.get_ylim()[1] * 1.2)  # room for the legend
        ax.legend(fontsize=7, ncol=len(cols), loc="upper center")
    for ax in axes:
        ax.set_xticks(x, [n.replace("_", "\n") for n in names], fontsize=7)
        for i, n in enumerate(names):
            if n not in ok:
                ax.text(i, 0, "refused", rotation=90, ha="center", va="bottom", fontsize=7)
    fig.suptitle(
        f"Spur vs helical (ε_β = 1), rigid vs mounted, at {numbers['speed_rad_s']:g} rad/s, "
        f"{numbers['torque_Nm']:g} N·m; film = the paper's short bearings, lin = their "
        "coefficients at the spur static state",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report_lines(out_dir: Path, plan, elements: int | None = None):
    """The report section "Helical gears and flexible mounts at the paper's point":
    (report lines, report.json numbers, {figure id: path})."""
    out_dir = Path(out_dir)
    L = ["## Helical gears and flexible mounts at the paper's point\n"]
    short = too_short(plan)
    if short:
        L.append(f"*(not run: {short})*\n")
        return L, {"skipped": short}, {}
    num = section_numbers(out_dir, plan, elements)
    v, g, mo = num["variants"], num["geometry"], num["mounts"]
    gs, gh = g["spur"], g["helical"]
    L.append(
        f"The paper's further work (issue 20), run monolithically at {plan.speed_ref:g} rad/s, "
        f"{plan.torque_ref:g} N·m, m·e = {plan.unbalance_ref * 1e3:g} mm, "
        f"{plan.periods} mesh periods (`cosim.analysis.paper_helical`; runs in "
        f"`{SECTION_DIR}/`). The helical pair keeps the spur pair's transverse geometry "
        f"(m_t = {gh['transverse_module_m'] * 1e3:.4g} mm, α_t = "
        f"{gh['transverse_pressure_angle_deg']:.4g}°, nominal centre distance "
        f"{gh['centre_distance_m'] * 1e3:.4f} mm, "
        f"{abs(gh['centre_distance_m'] - gs['centre_distance_m']):.1e} m from the spur pair's, "
        f"ε_α = {gh['transverse_contact_ratio']:.6f} against "
        f"{gs['transverse_contact_ratio']:.6f}) with β = {gh['helix_angle_deg']:.3f}° "
        f"(m_n = {gh['normal_module_m'] * 1e3:.4f} mm, α_n = "
        f"{gh['normal_pressure_angle_deg']:.3f}°), so that ε_β = b sin β / (π m_n) = "
        f"{gh['overlap_ratio']:.6f} over b = {gh['face_width_m'] * 1e3:g} mm "
        f"(ε_γ = {gh['total_contact_ratio']:.3f}); "
        "the mesh stiffness is ISO 6336's for each pair. Mounted: each bearing on its own "
        f"pedestal of {mo['mass_kg']:g} kg, {mo['stiffness_N_per_m']:.3g} N/m and "
        f"{mo['damping_N_s_per_m']:.3g} N·s/m in x and y (alone: "
        f"{mo['natural_frequency_hz']:.0f} Hz = {MountChoice().frequency_ratio:g} × the mesh "
        f"frequency {num['mesh_hz']:.0f} Hz, ζ = {mo['damping_ratio']:g}; a housing's share "
        "with its first modes in the low kHz). Bearings: *film* = the paper's short "
        "journal bearings; *lin* = spring bearings carrying those films' 8 coefficients at "
        "the spur pair's static state, the same for every variant (the paper's linear "
        "theory, frozen), because the helical pair's axial force tilts the gear more than "
        "the short bearings of the output shaft carry.\n"
    )
    L.append(
        "R as in the rest of the report; |F| peak-to-peak over the last gear revolution; "
        "force to ground at the mesh frequency: per bearing √(|F̂x|² + |F̂y|²) of the "
        "Fourier coefficients at f_m over the last gear revolution "
        "(whole mesh periods, Hann window) of the bearing force on rigid ground, and of "
        "the pedestal's spring and dashpot force k·x + c·v on a mount; *total* is the "
        "same of the vector sum over the four bearings (the ground as one body).\n"
    )
    names = list(v)
    bearings = next((list(e["p2p_N"]) for e in v.values() if e["status"] == "ok"), [])
    L.append(
        "| variant | gear | bearings | mounts | R | "
        + " | ".join(f"p-p {b} (N)" for b in bearings)
        + " | "
        + " | ".join(f"f_m {b} (N)" for b in bearings)
        + " | f_m total (N) |"
    )
    L.append("|---" * (5 + 2 * len(bearings)) + "|---|")
    for n in names:
        e = v[n]
        mounts = "pedestals" if e["mounted"] else "rigid"
        head = f"| {n} | {e['gear']} | {e['bearings']} | {mounts} |"
        if e["status"] != "ok":
            reason = e["reason"].split(";")[0].replace("|", "/").replace("\n", " ")[:240]
            L.append(f"{head} {e['status']}: {reason} |" + " |" * (2 * len(bearings) + 1))
            continue
        L.append(
            f"{head} {e['R']:.3f} | "
            + " | ".join(f"{e['p2p_N'][b]:.0f}" for b in bearings)
            + " | "
            + " | ".join(f"{e['ground_mesh_N'][b]:.1f}" for b in bearings)
            + f" | {e['ground_mesh_N']['total']:.1f} |"
        )
    L.append("")

    def fig(n: str, key: str, sub: str | None = None):
        e = v.get(n, {})
        if e.get("status") != "ok":
            return None
        return e[key] if sub is None else e[key][sub]

    def total(a: str, b: str) -> str:
        return _change(fig(a, "ground_mesh_N", "total"), fig(b, "ground_mesh_N", "total"),
                       ".0f", " N")  # fmt: skip

    findings = []
    for bs, label in (("", "film bearings"), ("_lin", "linearised bearings")):
        findings.append(
            f"- Helical against spur, {label}, rigid ground: R "
            f"{_change(fig('spur' + bs, 'R'), fig('helical' + bs, 'R'))}; force to ground at "
            f"f_m (total) {total(f'spur{bs}', f'helical{bs}')}."
        )
        for gear in ("spur", "helical"):
            a, b = f"{gear}{bs}", f"{gear}{bs}_mounted"
            findings.append(
                f"- Mounted against rigid, {gear}, {label}: R {_change(fig(a, 'R'), fig(b, 'R'))}; "
                f"force to ground at f_m (total) {total(a, b)}."
            )
    L.extend(findings)
    L.append("")
    mounted = [n for n in names if v[n]["status"] == "ok" and v[n].get("pedestal_mesh_um")]
    if mounted:
        L.append("Pedestal displacement at f_m, √(|x̂|² + |ŷ|²) (µm; the housing vibration):\n")
        L.append("| variant | " + " | ".join(bearings) + " |")
        L.append("|---" * (1 + len(bearings)) + "|")
        for n in mounted:
            amp = v[n]["pedestal_mesh_um"]
            L.append(f"| {n} | " + " | ".join(f"{amp[b]:.3f}" for b in bearings) + " |")
        L.append("")
    if elements is None:
        L.extend(_reference_check(out_dir, plan, v))
    figs = {}
    if any(e["status"] == "ok" for e in v.values()):
        path = plot_section(num, out_dir / "fig_helical_mounts.png")
        figs["helical_mounts"] = path
        L.append(
            "![Spur vs helical, rigid vs mounted: R, bearing force peak-to-peak and the force "
            "to ground at the mesh frequency](fig_helical_mounts.png)\n"
        )
    return L, num, figs
