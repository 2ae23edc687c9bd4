"""Short vs finite bearings: the paper's Figs. 6–9 with both film theories, measured.

The paper's bearings are short (L/D = 0.2) and it models them with the
short-bearing theory (L/D → 0). This module compares, on sweep rows, the
non-linear short bearing (sweep bearing ``nonlinear``) with the finite-length
bearing (``finite``: Reynolds equation with Swift–Stieber cavitation) on the
same system — at the paper's L/D and at the variants of
:func:`cosim.physics.structure.l_over_d_variant` — and says, by fixed rules,
where the short-bearing assumption matters.

The rules, fixed before any data is looked at (the thresholds are those of
:mod:`cosim.analysis.observations`):

- the gap of a quantity is |x_short − x_finite| / |x_finite| per speed (the
  finite bearing is the fuller theory, so it is the reference); its sign
  (short above or below finite) is the median of the signed gap;
- per figure the *worst* case counts (the largest median gap over its torques
  or unbalances): ≤ :data:`~cosim.analysis.observations.CLOSE` (5 %) the
  short-bearing assumption is *negligible* there, ≤
  :data:`~cosim.analysis.observations.FAR` (15 %) *moderate*, beyond *large*;
- the gap sits *at high speeds* when its median over the upper half of the
  speed range is at least :data:`CONCENTRATED` (2) times the lower half's,
  *at low speeds* in the opposite case, else it is *spread* over the range;
- against the paper's own question (linear vs non-linear bearings, the same
  quantity and cases at the paper's L/D) the short-vs-finite gap is *smaller*
  or *larger* (worst medians compared).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.analysis.observations import (
    CLOSE,
    gap_stats,
    grade,
    median_or_nan,
    paired,
    pct,
    speed_split,
    worst,
)
from cosim.analysis.sweep_plots import at_speeds, plot_vs_speed, same, select

SHORT, FINITE = "nonlinear", "finite"
LABELS = {SHORT: "short", FINITE: "finite"}
#: a gap is concentrated in one half of the speed range when its median there is
#: at least this many times the other half's
CONCENTRATED = 2.0
NEGLIGIBLE, MODERATE, LARGE = "negligible", "moderate", "large"


@dataclass(frozen=True)
class Figure:
    """A quantity compared short vs finite against speed, one case per value of
    ``vary`` (torque or unbalance): one of the paper's Figs. 6–9 (``plot``) or
    the smallest film thickness, which the paper does not draw.

    ``quantity`` is a sweep.csv column, or ``h_min_b``: the smallest film
    thickness of bearing b over the run relative to its clearance, 1 − eps_max_b.
    """

    fid: str
    quantity: str
    vary: str
    title: str
    what: str
    plot: bool = True


FIGURES = (
    Figure("fig06", "dynamic_factor", "torque", "Fig. 6 — R vs speed, several torques",
           "R (Fig. 6)"),
    Figure("fig07", "bearing_force_p2p_gear_rev_1", "torque",
           "Fig. 7 — peak-to-peak |F1| (pinion shaft), several torques",
           "the bearing-1 force (Fig. 7)"),
    Figure("fig08", "bearing_force_p2p_gear_rev_3", "torque",
           "Fig. 8 — peak-to-peak |F3| (gear shaft), several torques",
           "the bearing-3 force over the torques (Fig. 8)"),
    Figure("fig09", "bearing_force_p2p_gear_rev_3", "unbalance",
           "Fig. 9 — peak-to-peak |F3| (gear shaft), several unbalances",
           "the bearing-3 force over the unbalances (Fig. 9)"),
    Figure("hmin1", "h_min_1", "torque", "smallest film thickness in bearing 1",
           "the smallest film thickness in bearing 1", plot=False),
    Figure("hmin3", "h_min_3", "torque", "smallest film thickness in bearing 3",
           "the smallest film thickness in bearing 3", plot=False),
)  # fmt: skip
#: the paper's observations module measures linear vs non-linear R for the torques in
#: ``R_gap`` and the bearing forces in ``p2p_gap``: the same cases as the figures
_LINEAR_KEYS = {"fig06": "R", "fig07": 1, "fig08": 3, "fig09": 3}


def _with_film_thickness(rows: Sequence[dict]) -> list[dict]:
    """Rows with ``h_min_b`` = 1 − eps_max_b (b = 1..4): the smallest film thickness
    over the run over the clearance (C cancels in a relative gap between two runs
    of the same bearing)."""
    return [
        {**r, **{f"h_min_{b}": 1.0 - r[f"eps_max_{b}"] for b in range(1, 5) if f"eps_max_{b}" in r}}
        for r in rows
    ]


def film_gap(rows: Sequence[dict], quantity: str, split: float, **fixed) -> dict:
    """Short vs finite relative gap of one quantity over speed.

    Args:
        rows: sweep rows of one engine, viscosity and L/D.
        quantity: a sweep.csv column. split: speed (rad/s) between the lower
            and the upper half of the range. fixed: e.g. ``torque=200.0``.

    Returns:
        {``median``, ``max`` of |x_short − x_finite| / |x_finite|; ``signed``:
        median of (x_short − x_finite) / |x_finite|; ``low``, ``high``: median
        gap at speeds ≤ / > split; ``max_speed``: where the max is (rad/s);
        ``n``: speeds where both ran} — NaN where nothing could be compared.
    """
    s, fin, short = paired(list(rows), quantity, models=(FINITE, SHORT), **fixed)
    signed = (short - fin) / np.maximum(np.abs(fin), 1e-300)
    gap = np.abs(signed)
    return {
        **gap_stats(s, gap, split),
        "signed": median_or_nan(signed),
        "max_speed": float(s[int(np.argmax(gap))]) if gap.size else math.nan,
    }


def measure_films(
    rows: Sequence[dict],
    speeds: Sequence[float],
    torques: Sequence[float],
    unbalances: Sequence[float],
    torque_ref: float,
    unbalance_ref: float,
    engine: str,
    viscosity: float,
    l_over_d: float,
) -> dict:
    """Short vs finite gaps of Figs. 6–9 at one L/D.

    Args:
        rows: sweep rows (:func:`cosim.sweep.load_sweep`); only those at the given
            speeds (rad/s), engine, viscosity (Pa·s) and L/D count.
        torques: N·m, at m·e = ``unbalance_ref`` (m) (Figs. 6–8).
        unbalances: m, at ``torque_ref`` N·m (Fig. 9).

    Returns:
        {figure id (:data:`FIGURES`): {value of the varied parameter: :func:`film_gap`}}.
    """
    keep = select(at_speeds(rows, speeds), engine=engine, viscosity=viscosity, l_over_d=l_over_d)
    keep = _with_film_thickness(keep)
    split = speed_split(speeds)
    out: dict = {}
    for fig in FIGURES:
        values = torques if fig.vary == "torque" else unbalances
        fixed = (
            (lambda v: {"torque": v, "unbalance": unbalance_ref})
            if fig.vary == "torque"
            else (lambda v: {"torque": torque_ref, "unbalance": v})
        )
        out[fig.fid] = {v: film_gap(keep, fig.quantity, split, **fixed(v)) for v in values}
    return out


def importance(x: float) -> str:
    """How much the short-bearing assumption matters for a gap (module docstring): the
    thresholds of a "close" claim (:func:`cosim.analysis.observations.grade`)."""
    return grade(x, (NEGLIGIBLE, MODERATE, LARGE))


def where(low: float, high: float) -> str:
    """ "high speeds", "low speeds" or "spread" (module docstring), "no data"."""
    if not (np.isfinite(low) and np.isfinite(high)):
        return "no data"
    if high >= CONCENTRATED * low and high > 0:
        return "high speeds"
    if low >= CONCENTRATED * high and low > 0:
        return "low speeds"
    return "spread"


def summarize(gaps: dict, linear_worst: dict | None = None) -> dict:
    """Per figure: the worst case and the verdicts of the module's rules.

    Args:
        gaps: :func:`measure_films`'s dict at one L/D.
        linear_worst: {figure id: worst median linear vs non-linear gap} at the
            paper's L/D (:func:`linear_worst`), or None.

    Returns:
        {figure id: {``worst`` (median gap of the worst case), ``at`` (its
        torque N·m or unbalance m), ``importance``, ``where``, ``sign`` ("short
        above", "short below", "mixed": the cases' signed medians), ``signed``
        (the worst case's), ``low``, ``high``, ``max``, ``max_speed``,
        ``linear`` (linear vs non-linear worst, or NaN), ``than_linear``
        ("smaller", "larger" or "no data")}}.
    """
    out = {}
    for fig in FIGURES:
        cases = gaps.get(fig.fid, {})
        known = {v: g for v, g in cases.items() if np.isfinite(g["median"])}
        lin = (linear_worst or {}).get(fig.fid, math.nan)
        if not known or len(known) < len(cases):
            out[fig.fid] = {"worst": math.nan, "at": math.nan, "importance": "no data",
                            "where": "no data", "sign": "no data", "signed": math.nan,
                            "low": math.nan, "high": math.nan, "max": math.nan,
                            "max_speed": math.nan, "linear": lin,
                            "than_linear": "no data"}  # fmt: skip
            continue
        at = max(known, key=lambda v: known[v]["median"])
        g = known[at]
        signs = {np.sign(c["signed"]) for c in known.values()}
        sign = "short above" if signs == {1.0} else "short below" if signs == {-1.0} else "mixed"
        than = "no data" if not np.isfinite(lin) else "smaller" if g["median"] < lin else "larger"
        out[fig.fid] = {"worst": g["median"], "at": at, "importance": importance(g["median"]),
                        "where": where(g["low"], g["high"]), "sign": sign,
                        "signed": g["signed"], "low": g["low"], "high": g["high"],
                        "max": g["max"], "max_speed": g["max_speed"], "linear": lin,
                        "than_linear": than}  # fmt: skip
    return out


def linear_worst(obs: dict, torques: Sequence[float], unbalances: Sequence[float]) -> dict:
    """{figure id: worst median linear vs non-linear gap} from
    :func:`cosim.analysis.observations.measure`'s dict (the paper's question on
    the same quantities and cases), NaN where a case has no data."""
    out = {}
    for fig in FIGURES:
        key = _LINEAR_KEYS.get(fig.fid)
        if key is None:
            out[fig.fid] = math.nan
            continue
        if key == "R":
            meds = [obs["R_gap"][t]["median"] for t in torques]
        else:
            values = torques if fig.vary == "torque" else unbalances
            meds = [obs["p2p_gap"][(fig.vary, v, key)]["median"] for v in values]
        out[fig.fid] = worst(meds)
    return out


def _case(fig: Figure, value: float) -> str:
    return f"{value:g} N·m" if fig.vary == "torque" else f"m·e = {value * 1e3:g} mm"


def findings(
    summaries: dict[float, dict],
    static: dict[float, dict[str, tuple[float, float]]],
    paper_l_over_d: float,
) -> list[str]:
    """The paragraph on where the short-bearing assumption matters, one sentence
    per item, every one of them from the numbers given.

    Args:
        summaries: {L/D: :func:`summarize`'s dict}.
        static: {L/D: {"short": (ε1, ε3), "finite": (ε1, ε3)}}: static
            eccentricities of bearings 1 and 3 at the reference point.
        paper_l_over_d: the paper's L/D (its comparison with the linear gap).
    """
    out = []
    for ld in sorted(summaries):
        sm = summaries[ld]
        e = static.get(ld)
        head = f"At L/D = {ld:g}"
        if e:
            head += (
                f" the short theory puts bearings 1 / 3 at static ε {e['short'][0]:.3f} / "
                f"{e['short'][1]:.3f} where the finite bearing sits at {e['finite'][0]:.3f} / "
                f"{e['finite'][1]:.3f}"
                + (
                    " (it overestimates the load capacity)"
                    if e["short"][0] < e["finite"][0] and e["short"][1] < e["finite"][1]
                    else ""
                )
                + "; over the speed range"
            )
        parts = []
        for fig in FIGURES:
            s = sm[fig.fid]
            if s["importance"] == "no data":
                parts.append(f"{fig.what}: no data")
                continue
            loc = {"high speeds": ", mostly at high speeds", "low speeds": ", mostly at low speeds",
                   "spread": ""}.get(s["where"], "")  # fmt: skip
            sign = {"short above": "short above finite", "short below": "short below finite",
                    "mixed": "no common sign"}[s["sign"]]  # fmt: skip
            parts.append(
                f"{fig.what} differs by a median {pct(s['worst'])} at worst "
                f"({_case(fig, s['at'])}; {sign}{loc}): **{s['importance']}**"
            )
        out.append(f"{head}: " + "; ".join(parts) + ".")
        if same(ld, paper_l_over_d):
            smaller = [f for f in FIGURES if sm[f.fid]["than_linear"] == "smaller"]
            larger = [f for f in FIGURES if sm[f.fid]["than_linear"] == "larger"]
            if smaller or larger:
                text = "Against the paper's own question at this L/D, linear vs non-linear: "
                bits = []
                if smaller:
                    bits.append(
                        "the film theory moves less than the bearing model for "
                        + ", ".join(
                            f"{f.what}: {pct(sm[f.fid]['worst'])} against "
                            f"{pct(sm[f.fid]['linear'])}"
                            for f in smaller
                        )
                    )
                if larger:
                    bits.append(
                        "more for "
                        + ", ".join(
                            f"{f.what}: {pct(sm[f.fid]['worst'])} against "
                            f"{pct(sm[f.fid]['linear'])}"
                            for f in larger
                        )
                    )
                out.append(text + "; ".join(bits) + ".")
    lds = sorted(summaries)
    if len(lds) > 1:
        a, b = lds[0], lds[-1]
        grow = []
        for fig in FIGURES:
            x, y = summaries[a][fig.fid]["worst"], summaries[b][fig.fid]["worst"]
            if np.isfinite(x) and np.isfinite(y) and x > 0:
                grow.append(f"{fig.what} ×{y / x:.1f}")
        if grow:
            out.append(f"From L/D = {a:g} to {b:g} the worst gaps change by: {', '.join(grow)}.")
    matters = {
        f.fid: [ld for ld in lds if summaries[ld][f.fid]["importance"] in (MODERATE, LARGE)]
        for f in FIGURES
    }
    listed = [
        f"{f.what} (L/D = {', '.join(f'{ld:g}' for ld in matters[f.fid])})"
        for f in FIGURES
        if matters[f.fid]
    ]
    figures = [f for f in FIGURES if f.plot]
    drawn = [f for f in figures if matters[f.fid]]
    out.append(
        f"In short, the short-bearing assumption matters (worst median gap beyond "
        f"{100 * CLOSE:g} %) for: {', '.join(listed) if listed else 'nothing compared here'}; "
        + (
            f"it changes none of the paper's Figs. 6–9 by more than {100 * CLOSE:g} % at "
            f"L/D = {', '.join(f'{ld:g}' for ld in lds)}."
            if not drawn
            else f"of the paper's figures: {', '.join(f.what for f in drawn)}."
        )
    )
    return out


def plot_film_figures(
    out_dir: Path,
    rows: Sequence[dict],
    speeds: Sequence[float],
    l_over_d: float,
    torque_ref: float,
    unbalance_ref: float,
    engine: str,
    viscosity: float,
) -> dict[str, Path]:
    """Figs. 6–9 short vs finite at one L/D: {``fig06_films_ld0.2`` …: path}."""
    grid_rows = select(at_speeds(rows, speeds), engine=engine, viscosity=viscosity,
                       l_over_d=l_over_d)  # fmt: skip
    figs = {}
    for fig in (f for f in FIGURES if f.plot):
        fixed = {"unbalance": unbalance_ref} if fig.vary == "torque" else {"torque": torque_ref}
        where_ = (f"m·e = {unbalance_ref * 1e3:g} mm" if fig.vary == "torque"
                  else f"C = {torque_ref:g} N·m")  # fmt: skip
        name = f"{fig.fid}_films_ld{l_over_d:g}"
        p = plot_vs_speed(
            grid_rows, fig.quantity, fig.vary, Path(out_dir) / f"{name}.png",
            f"{fig.title} ({where_})\nshort (solid) vs finite (dash-dot) bearings, "
            f"L/D = {l_over_d:g}",
            models=(SHORT, FINITE), model_labels=LABELS, **fixed,
        )  # fmt: skip
        if p:
            figs[name] = p
    return figs


__all__ = [
    "FIGURES",
    "film_gap",
    "measure_films",
    "summarize",
    "linear_worst",
    "importance",
    "where",
    "findings",
    "plot_film_figures",
    "CONCENTRATED",
    "NEGLIGIBLE",
    "MODERATE",
    "LARGE",
]
