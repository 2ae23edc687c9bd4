"""The paper's observations (§3-1, §3-2, conclusions) measured on sweep rows, and
the verdicts computed from them.

:func:`measure` turns the rows of one viscosity into numbers (relative
differences between the bearing models, trends over torque and unbalance,
journals beyond their clearance); :func:`verdicts` turns those numbers, the
reference run's orbit and spectrum figures and the mesh-mode frequency into
one :class:`Verdict` per observation of the paper. The rules are fixed here,
once, before any data is looked at:

- "close" claims (the paper's "very close", "very similar", "very limited"):
  the median relative difference over speed ≤ :data:`CLOSE` (5 %) agrees,
  ≤ :data:`FAR` (15 %) partly agrees, beyond differs;
- "deviates significantly": the difference exceeds :data:`FAR`;
- trends ("falls as the torque rises", "grows with unbalance"): strictly
  monotone over the values agrees, only from the first to the last value
  partly agrees, else differs;
- the paper's orbits stay inside the clearance for both theories: no
  linear-bearing run beyond it agrees, at most :data:`FEW` (5 %) of them
  partly agrees.

Relative differences are |x_nl − x_lin| / |x_nl| (the non-linear model is the
reference); ``nan`` where nothing could be compared, which gives "no data".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.analysis.sweep_plots import at_speeds, curve, same, select

CLOSE = 0.05
FAR = 0.15
FEW = 0.05
#: the R maximum is "at the tooth critical frequency" within this relative speed
CRITICAL_SPAN = 0.10

AGREES, PARTLY, DIFFERS, NO_DATA = "agrees", "partly agrees", "differs", "no data"
SCORE = {AGREES: 1.0, PARTLY: 0.5, DIFFERS: 0.0}
BEARINGS = ("nonlinear", "linear")


@dataclass(frozen=True)
class Verdict:
    """One observation of the paper against this model.

    Attributes:
        key: short identifier. source: where the paper says it (figure, section).
        claim: the paper's statement. verdict: agrees / partly agrees / differs /
        no data. evidence: the numbers the verdict rests on.
    """

    key: str
    source: str
    claim: str
    verdict: str
    evidence: str


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(a), 1e-300)


def median_or_nan(x: np.ndarray) -> float:
    """The median of x, NaN when x is empty."""
    return float(np.median(x)) if x.size else math.nan


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else math.nan


def pct(x: float) -> str:
    """A fraction as a percentage with one decimal ("n/a" when not finite)."""
    return "n/a" if not np.isfinite(x) else f"{100 * x:.1f} %"


def paired(
    rows: list[dict], quantity: str, models: Sequence[str] = BEARINGS, **fixed
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speeds, first model, second model) where both ran (default nonlinear, linear)."""
    s_n, v_n, _ = curve(select(rows, bearing=models[0], **fixed), quantity)
    s_l, v_l, _ = curve(select(rows, bearing=models[1], **fixed), quantity)
    common = sorted(set(s_n) & set(s_l))
    a = np.array([v_n[list(s_n).index(s)] for s in common])
    b = np.array([v_l[list(s_l).index(s)] for s in common])
    ok = np.isfinite(a) & np.isfinite(b)
    return np.array(common)[ok], a[ok], b[ok]


def speed_split(speeds: Sequence[float]) -> float:
    """The speed (rad/s) between the lower and the upper half of a speed grid: its median."""
    return float(np.median(np.asarray(speeds, float)))


def gap_stats(speeds: np.ndarray, rel: np.ndarray, split: float) -> dict:
    """A relative difference over speed summarised: {``median``, ``max``, ``n`` (speeds),
    ``low``, ``high`` (median over the speeds ≤ / > ``split``)}, NaN where empty."""
    return {
        "median": median_or_nan(rel),
        "max": _max(rel),
        "n": int(speeds.size),
        "low": median_or_nan(rel[speeds <= split]),
        "high": median_or_nan(rel[speeds > split]),
    }


def _gap(rows: list[dict], quantity: str, split: float, **fixed) -> dict:
    """Linear vs non-linear relative difference of a quantity over speed."""
    s, a, b = paired(rows, quantity, **fixed)
    return gap_stats(s, _rel(a, b), split)


def measure(
    rows: Sequence[dict],
    speeds: Sequence[float],
    torques: Sequence[float],
    unbalances: Sequence[float],
    torque_ref: float,
    unbalance_ref: float,
    engine: str | None = None,
    viscosity: float | None = None,
) -> dict:
    """The paper's observations measured on sweep rows (numbers only).

    Args:
        rows: sweep rows (:func:`cosim.sweep.load_sweep`); only those at the
            given speeds (rad/s), ``engine`` and ``viscosity`` (Pa·s) count.
        torques: N·m, at m·e = ``unbalance_ref`` (m) (Figs. 6–8).
        unbalances: m, at ``torque_ref`` (Figs. 9, 10).

    Returns a dict:
        ``R_gap[t]``, ``R_gap_u[u]``: linear vs non-linear R ({median, max, n,
        low, high} of the relative difference; low/high = median over the
        lower/upper half of the speed range); ``R_by_torque[(t, bearing)]``:
        (max R, its speed, mean R, runs ok, runs failed);
        ``R_mean_common[bearing]``: mean R per torque over the speeds where
        every torque ran; ``p2p_gap[(kind, value, b)]``: the same gap for the
        peak-to-peak film force of bearing b over the last gear revolution
        (kind "torque" or "unbalance"); ``R_change_u[(bearing, u)]``: relative
        change of R against the m·e = unbalance_ref curve ({median, max, n});
        ``linear_through_wall``: (linear runs with ε_max ≥ 1, linear runs ok);
        ``failed``: (failed runs, runs); ``R_peak``: (speed of the max R,
        max R) of the non-linear model at torque_ref, unbalance_ref.
    """
    keep = at_speeds(rows, speeds)
    if engine is not None:
        keep = select(keep, engine=engine)
    if viscosity is not None:
        keep = select(keep, viscosity=viscosity)
    split = speed_split(speeds)
    u0, t0 = unbalance_ref, torque_ref
    obs: dict = {
        "R_gap": {},
        "R_gap_u": {},
        "R_by_torque": {},
        "R_mean_common": {},
        "p2p_gap": {},
        "R_change_u": {},
    }
    for t in torques:
        obs["R_gap"][t] = _gap(keep, "dynamic_factor", split, torque=t, unbalance=u0)
        for b in (1, 3):
            q = f"bearing_force_p2p_gear_rev_{b}"
            obs["p2p_gap"][("torque", t, b)] = _gap(keep, q, split, torque=t, unbalance=u0)
    for bearing in BEARINGS:
        by_t = {}
        for t in torques:
            sp, v, failed = curve(
                select(keep, torque=t, unbalance=u0, bearing=bearing), "dynamic_factor"
            )
            ok = np.isfinite(v)
            by_t[t] = {s: x for s, x in zip(sp, v, strict=True) if np.isfinite(x)}
            if ok.any():
                k = int(np.nanargmax(v))
                obs["R_by_torque"][(t, bearing)] = (
                    float(np.nanmax(v)),
                    float(sp[k]),
                    float(np.nanmean(v)),
                    int(ok.sum()),
                    int(failed.size),
                )
        common = set.intersection(*(set(d) for d in by_t.values())) if by_t else set()
        obs["R_mean_common"][bearing] = [
            float(np.mean([by_t[t][s] for s in common])) if common else math.nan for t in torques
        ]
    for u in unbalances:
        obs["R_gap_u"][u] = _gap(keep, "dynamic_factor", split, torque=t0, unbalance=u)
        for b in (1, 3):
            q = f"bearing_force_p2p_gear_rev_{b}"
            obs["p2p_gap"][("unbalance", u, b)] = _gap(keep, q, split, torque=t0, unbalance=u)
    for bearing in BEARINGS:
        sp0, v0, _ = curve(select(keep, torque=t0, unbalance=u0, bearing=bearing), "dynamic_factor")
        ref = {s: x for s, x in zip(sp0, v0, strict=True) if np.isfinite(x)}
        for u in unbalances:
            if same(u, u0):
                continue
            sp, v, _ = curve(
                select(keep, torque=t0, unbalance=u, bearing=bearing), "dynamic_factor"
            )
            pairs = [(ref[s], x) for s, x in zip(sp, v, strict=True) if s in ref and np.isfinite(x)]
            r0, r1 = np.array(pairs).T if pairs else (np.array([]), np.array([]))
            rel = _rel(r0, r1)
            obs["R_change_u"][(bearing, u)] = {
                "median": median_or_nan(rel),
                "max": _max(rel),
                "n": len(pairs),
            }
    lin = [r for r in select(keep, bearing="linear") if r["status"] == "ok"]
    obs["linear_through_wall"] = (
        sum(1 for r in lin if max(r[f"eps_max_{b}"] for b in (1, 2, 3, 4)) >= 1),
        len(lin),
    )
    obs["failed"] = (sum(1 for r in keep if r["status"] != "ok"), len(keep))
    peak = obs["R_by_torque"].get((t0, "nonlinear"))
    obs["R_peak"] = (peak[1], peak[0]) if peak else (math.nan, math.nan)
    return obs


# ---------------------------------------------------------------- verdict rules


def grade(
    x: float,
    labels: tuple[str, str, str] = (AGREES, PARTLY, DIFFERS),
    limits: tuple[float, float] = (CLOSE, FAR),
) -> str:
    """``labels[0]`` when x ≤ ``limits[0]``, ``labels[1]`` when x ≤ ``limits[1]``, else
    ``labels[2]``; "no data" when x is not finite. The one rule of every "how far
    apart" verdict: the "close" claims here, the short-vs-finite importance
    (:func:`cosim.analysis.film_comparison.importance`)."""
    if not np.isfinite(x):
        return NO_DATA
    return labels[0] if x <= limits[0] else labels[1] if x <= limits[1] else labels[2]


def closeness(x: float) -> str:
    """Verdict of a "close" claim from a relative difference (see the module docstring)."""
    return grade(x)


def trend(values: Sequence[float], rising: bool) -> str:
    """Verdict of a monotone-trend claim: strictly monotone agrees, last beyond
    first partly agrees, else differs ("no data" with fewer than two values)."""
    v = [x for x in values if np.isfinite(x)]
    if len(v) < 2 or len(v) < len(values):
        return NO_DATA
    sign = 1.0 if rising else -1.0
    if all(sign * (b - a) > 0 for a, b in zip(v, v[1:], strict=False)):
        return AGREES
    return PARTLY if sign * (v[-1] - v[0]) > 0 else DIFFERS


def _count(n_ok: int, n: int) -> str:
    """All of n agree, some partly, none differs."""
    if n == 0:
        return NO_DATA
    return AGREES if n_ok == n else PARTLY if n_ok > 0 else DIFFERS


def worst(values: Sequence[float]) -> float:
    """The largest of ``values``, NaN when there is none or one is not finite."""
    v = [x for x in values if np.isfinite(x)]
    return max(v) if v and len(v) == len(values) else math.nan


def _seq(values: Sequence[float], fmt=pct) -> str:
    return " → ".join(fmt(v) for v in values)


def verdicts(
    obs: dict,
    torques: Sequence[float],
    unbalances: Sequence[float],
    reference: dict | None = None,
    mesh_mode_hz: ToothMode | float | None = None,
    teeth_pinion: int = 26,
) -> list[Verdict]:
    """One verdict per observation of the paper, computed from :func:`measure`'s numbers.

    Args:
        obs: :func:`measure`'s dict. torques (N·m), unbalances (m): as given to it.
        reference: the reference run's figures (:func:`cosim.analysis.paper.orbit_counts`
            and the |F1| spectrum: ``loops``, ``revolutions``, ``dominant_order``,
            ``amp_rev``, ``amp_mesh`` N); None = observations 1–2 have no data.
        mesh_mode_hz: the "major tooth critical frequency": the damped tooth mode
            at the R maximum's speed (:func:`tooth_mode`, whose evidence text then
            says why it is that mode), or its frequency (Hz); None = no data. The
            critical speed is 2π f / z₁: the tooth mode moves 2 % over 100–1200
            rad/s, so this lies within 0.2 % of the crossing (1054.5 against
            1053.4 rad/s from f at 1020 rad/s).
        teeth_pinion: z1 (mesh order per pinion revolution).
    """
    out: list[Verdict] = []
    add = out.append
    us = [f"{u * 1e3:g}" for u in unbalances]
    ts = [f"{t:g}" for t in torques]

    # §3-1, Fig. 4: one loop per pinion revolution, the mesh oscillations on the orbit
    if reference:
        loops_ok = abs(reference["loops"] - reference["revolutions"]) < 0.6
        order_ok = reference["dominant_order"] == teeth_pinion
        v = _count(int(loops_ok) + int(order_ok), 2)
        ev = (
            f"{reference['loops']:.2f} loops in {reference['revolutions']:.2f} revolutions; "
            f"strongest order above z1/2: {reference['dominant_order']} (z1 = {teeth_pinion})"
        )
    else:
        v, ev = NO_DATA, "reference run missing"
    add(
        Verdict(
            "orbit",
            "§3-1, Fig. 4",
            "one orbit loop per pinion revolution, z1 = 26 mesh oscillations on the last orbit",
            v,
            ev,
        )
    )

    # §3-1, Fig. 5 and conclusion ii: |F1| dominated by the unbalance, mesh lines visible
    if reference:
        rev, mesh = reference["amp_rev"], reference["amp_mesh"]
        ratio = mesh / max(rev, 1e-300)
        v = AGREES if ratio < 1 and ratio >= 0.05 else PARTLY if ratio < 1 else DIFFERS
        ev = f"|F1| at once per revolution {rev:.0f} N, at the mesh frequency {mesh:.0f} N"
    else:
        v, ev = NO_DATA, "reference run missing"
    add(
        Verdict(
            "spectrum",
            "§3-1, Fig. 5; conclusion ii",
            "the once-per-revolution "
            "(unbalance) component prevails in |F1|, mesh components superimposed",
            v,
            ev,
        )
    )

    # §3-2, Fig. 6: R linear ≈ non-linear
    meds = [obs["R_gap"][t]["median"] for t in torques]
    add(
        Verdict(
            "R_close",
            "§3-2, Fig. 6",
            "R of the linear and non-linear theories very close",
            closeness(worst(meds)),
            f"median |ΔR|/R for C = {', '.join(ts)} N·m: {', '.join(map(pct, meds))}",
        )
    )

    # Fig. 6: the maximum of R at the major tooth critical frequency
    speed, r_max = obs["R_peak"]
    tooth = mesh_mode_hz if isinstance(mesh_mode_hz, ToothMode) else None
    f_tooth = tooth.frequency if tooth else mesh_mode_hz
    if f_tooth and np.isfinite(speed):
        critical = 2 * math.pi * f_tooth / teeth_pinion
        off = abs(speed / critical - 1)
        v = grade(off, limits=(CRITICAL_SPAN, 2 * CRITICAL_SPAN))
        ev = (
            f"max R = {r_max:.2f} at {speed:g} rad/s; mesh frequency = mesh mode "
            f"({f_tooth:.0f} Hz) at {critical:.0f} rad/s"
        )
        if tooth:
            ev += (
                f" ({speed / critical - 1:+.1%}). The mesh mode is the damped tooth mode "
                f"(ζ = {tooth.damping_ratio:.3f}, mesh strain-energy share "
                f"{tooth.mesh_share:.2f}) of the system linearised on the film bearings' "
                "stiffness and damping at that speed's static state, as cosim model "
                f"--campbell finds it; the undamped {tooth.undamped:.0f} Hz mode on the "
                "bearings' stiffness alone is not a mode of the damped system (at kHz the "
                "film damping far exceeds the film stiffness and holds the journals). "
                "Where the teeth lose contact the mesh softens and R peaks a few per cent "
                "below the crossing"
            )
    else:
        v, ev = NO_DATA, "no R curve or no mesh mode"
    add(
        Verdict(
            "R_critical",
            "§3-2, Fig. 6",
            "R dominated by a jump at the major tooth critical frequency",
            v,
            ev,
        )
    )

    # Fig. 6: R falls as the torque rises (both theories)
    falls = {b: trend(obs["R_mean_common"][b], rising=False) for b in BEARINGS}
    n_ok = sum(falls[b] == AGREES for b in BEARINGS)
    v = NO_DATA if NO_DATA in falls.values() else _count(n_ok, 2)
    if v == DIFFERS and PARTLY in falls.values():
        v = PARTLY
    ev = "; ".join(
        f"{b}: mean R {_seq(obs['R_mean_common'][b], lambda x: f'{x:.2f}')}" for b in BEARINGS
    )
    add(
        Verdict(
            "R_torque",
            "§3-2, Fig. 6",
            "dynamic amplification reduced as the torque rises",
            v,
            f"{ev} for C = {', '.join(ts)} N·m",
        )
    )

    # Fig. 7: pinion-shaft bearing forces very similar, slightly more apart with load
    b1 = [obs["p2p_gap"][("torque", t, 1)]["median"] for t in torques]
    add(
        Verdict(
            "b1_close",
            "§3-2, Fig. 7",
            "bearing 1 (pinion shaft) forces of both theories very similar",
            closeness(worst(b1)),
            f"median |Δp2p|/p2p for C = {', '.join(ts)} N·m: {', '.join(map(pct, b1))}",
        )
    )
    add(
        Verdict(
            "b1_load",
            "§3-2, Fig. 7",
            "bearing 1: slightly larger differences as the load increases",
            trend(b1, rising=True),
            f"median gap {_seq(b1)}",
        )
    )

    # Fig. 8: gear-shaft bearing forces deviate significantly as speed or load increase
    b3 = [obs["p2p_gap"][("torque", t, 3)] for t in torques]
    grows = sum(g["high"] > g["low"] and g["high"] > FAR for g in b3)
    nan = any(not np.isfinite(g["high"]) for g in b3)
    add(
        Verdict(
            "b3_speed",
            "§3-2, Fig. 8",
            "bearing 3 (gear shaft): the theories deviate significantly as the speed increases",
            NO_DATA if nan else _count(grows, len(b3)),
            "median gap low → high speeds: "
            + "; ".join(
                f"{t} N·m {pct(g['low'])} → {pct(g['high'])}" for t, g in zip(ts, b3, strict=True)
            ),
        )
    )
    b3m = [g["median"] for g in b3]
    add(
        Verdict(
            "b3_load",
            "§3-2, Fig. 8",
            "bearing 3: the deviation grows with the load",
            trend(b3m, rising=True),
            f"median gap {_seq(b3m)} for C = {', '.join(ts)} N·m",
        )
    )
    contrast = sum(a > c for a, c in zip(b3m, b1, strict=True))
    add(
        Verdict(
            "b3_vs_b1",
            "§3-2, Figs. 7–8",
            "the gear shaft differs more than the pinion shaft",
            NO_DATA if nan or not all(map(np.isfinite, b1)) else _count(contrast, len(b1)),
            "median gap bearing 3 vs 1: "
            + ", ".join(f"{pct(a)} vs {pct(c)}" for a, c in zip(b3m, b1, strict=True)),
        )
    )

    # Fig. 9: larger unbalance, larger deviation on the gear shaft
    b3u = [obs["p2p_gap"][("unbalance", u, 3)]["median"] for u in unbalances]
    add(
        Verdict(
            "b3_unbalance",
            "§3-2, Fig. 9; conclusion i",
            "bearing 3: the deviation grows "
            "with the unbalance (large dynamic forces need the non-linear model)",
            trend(b3u, rising=True),
            f"median gap {_seq(b3u)} for m·e = {', '.join(us)} mm",
        )
    )

    # Fig. 10, conclusion iii: R moderately sensitive to unbalance; theories close for any
    change = [obs["R_change_u"][k]["median"] for k in sorted(obs["R_change_u"])]
    names = [f"{b} {k * 1e3:g} mm" for b, k in sorted(obs["R_change_u"])]
    add(
        Verdict(
            "R_unbalance",
            "§3-2, Fig. 10; conclusion iii",
            "tooth loads little sensitive to the unbalance",
            closeness(worst(change)) if change else NO_DATA,
            "median |ΔR|/R against m·e = ref: "
            + ", ".join(f"{n} {pct(c)}" for n, c in zip(names, change, strict=True)),
        )
    )
    ru = [obs["R_gap_u"][u]["median"] for u in unbalances]
    add(
        Verdict(
            "R_close_unbalance",
            "§3-2, Fig. 10",
            "R of both theories very close whatever the unbalance",
            closeness(worst(ru)),
            f"median |ΔR|/R for m·e = {', '.join(us)} mm: {', '.join(map(pct, ru))}",
        )
    )

    # Figs. 11-12: both theories' orbits inside the clearance
    beyond, n_lin = obs["linear_through_wall"]
    share = beyond / n_lin if n_lin else math.nan
    v = NO_DATA if not n_lin else AGREES if beyond == 0 else PARTLY if share <= FEW else DIFFERS
    add(
        Verdict(
            "orbits_inside",
            "§3-2, Figs. 11–12",
            "the linear theory's orbits stay inside the clearance, as the non-linear ones",
            v,
            f"{beyond} of {n_lin} linear-bearing runs with ε_max ≥ 1",
        )
    )
    return out


def score(found: Sequence[Verdict]) -> tuple[float, int]:
    """(agreement score, observations with data): agrees 1, partly 0.5, differs 0."""
    known = [v for v in found if v.verdict in SCORE]
    return sum(SCORE[v.verdict] for v in known), len(known)


@dataclass(frozen=True)
class ToothMode:
    """The tooth (mesh) mode of the linearised paper system at one speed.

    Attributes:
        speed: pinion speed of the operating point (rad/s).
        frequency: damped natural frequency Im λ / 2π (Hz) of the mode with the
            largest mesh strain-energy share, on the 8-coefficient film bearings
            (their stiffness *and* damping at that speed's static state).
        damping_ratio: −Re λ / |λ| of that mode.
        mesh_share: its mesh strain-energy share.
        undamped: the mode with the largest mesh share among the first 40 undamped
            modes on the bearings' symmetric stiffness without their damping (the
            modal-damping basis; Hz): what the report used to compare with.
    """

    speed: float
    frequency: float
    damping_ratio: float
    mesh_share: float
    undamped: float


def tooth_mode(params) -> ToothMode:
    """The damped tooth mode of ``GearShaftModel(params)`` (see :class:`ToothMode`).

    The damped modes are ``cosim model --campbell``'s
    (:func:`cosim.analysis.campbell.damped_eigen`: the state-space eigenproblem of
    :func:`cosim.physics.damping.damped_modes` on the model's full modal basis, an
    exact change of coordinates of :meth:`linearised_system`), with their complex
    shapes; the mesh share is the strain energy of the complex shape on the symmetric
    stiffness (:func:`cosim.analysis.campbell.energy_shares`). Among the underdamped
    modes the one with the largest mesh share is the tooth mode.
    """
    from cosim.analysis.campbell import damped_eigen, energy_shares
    from cosim.physics.structure import GearShaftModel

    model = GearShaftModel(params)
    freq, zeta, shapes = damped_eigen(model)
    shares = energy_shares(model, shapes)["mesh"]
    best = int(np.argmax(shares))
    n_und = min(40, len(model.natural_frequencies))
    und = [model.mode_energy_shares(j)["mesh"] for j in range(n_und)]
    return ToothMode(
        speed=float(params.speed),
        frequency=float(freq[best]),
        damping_ratio=float(zeta[best]),
        mesh_share=float(shares[best]),
        undamped=float(model.natural_frequencies[int(np.argmax(und))]),
    )


def mesh_mode_frequency(params) -> float:
    """The damped tooth mode's frequency (Hz) at ``params``' speed: :func:`tooth_mode`."""
    return tooth_mode(params).frequency


__all__ = [
    "Verdict",
    "measure",
    "verdicts",
    "score",
    "closeness",
    "grade",
    "trend",
    "paired",
    "gap_stats",
    "speed_split",
    "worst",
    "median_or_nan",
    "pct",
    "mesh_mode_frequency",
    "ToothMode",
    "tooth_mode",
    "CLOSE",
    "FAR",
    "FEW",
    "AGREES",
    "PARTLY",
    "DIFFERS",
    "NO_DATA",
]
