"""One run of a system file as ``cosim run FILE.toml`` and ``cosim sweep FILE.toml`` make it
(issue 19): its bearings swapped (``--bearing``), its unbalances scaled, in either engine.

A *variant* of a file is its TOML data with

- every film bearing's model replaced (:func:`swap_bearings`), as the paper's SSP swap
  does it: ``nonlinear`` → ``model = "short"``, ``finite`` → ``model = "finite"``,
  ``linear`` → ``model = "linear"`` (``film = "short"``: the 8 coefficients of the short
  film at the static state, what LinearJournalBearing.fmu gives). Spring bearings keep
  their K and C (they are no film to swap; :func:`spring_bearings` names them);
- every wheel's ``unbalance`` (kg m) multiplied by ``unbalance_scale``.

The monolithic engine runs the variant's description
(:func:`cosim.monolithic.simulate_system`); the FMU engine builds the variant's SSP
once per content (:func:`variant_ssp_path`, the variant's TOML written next to the
cache) and co-simulates it (:func:`cosim.system_cosim.simulate_system_ssp`), so a
swapped run through the FMUs carries the swapped file in its structure FMU and its
own bearing FMU per bearing. ``--bearing linear`` monolithically puts every film
bearing on its 8 coefficients about the short films' static state, as today's
paper run does (the FMU engine's structure solves its static state on those
coefficients: the two starts agree to the static Newton's 1e-10 C).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from pathlib import Path

from cosim.errors import InputError

#: ``--bearing`` of a system file: the paper's names (nonlinear = the short film)
SWAPS = ("nonlinear", "linear", "finite")
#: the film bearing models a swap replaces
FILM_MODELS = ("short", "finite", "linear")
_SWAP_MODEL = {"nonlinear": "short", "finite": "finite", "linear": "linear"}
#: the key of a linear bearing's film theory, kept only for model = "linear"
_FILM_ONLY = ("film",)


def read_data(path: Path | str) -> dict:
    """The TOML data of a system file, validated (SystemFileError otherwise)."""
    from cosim.physics.system import load_system
    from cosim.physics.system.description import tomllib

    load_system(path)  # every fault of the file, named, before a variant is made of it
    return tomllib.loads(Path(path).read_text(encoding="utf-8"))


def spring_bearings(data: dict) -> list[str]:
    """Names of the file's bearings a ``--bearing`` swap leaves as they are (springs)."""
    return [
        b.get("name", "?") for b in data.get("bearings", []) if b.get("model") not in FILM_MODELS
    ]


def swap_bearings(data: dict, bearing: str, source: str = "the system file") -> dict:
    """A copy of a system file's data with every film bearing's model set to ``bearing``'s.

    Args:
        data: the file's TOML data (not modified).
        bearing: "nonlinear" (short film), "finite" or "linear" (short film's
            coefficients).
        source: the file's name for messages.

    Raises:
        InputError: ``bearing`` unknown, or the file has no film bearing to swap.
    """
    if bearing not in SWAPS:
        raise InputError(
            f"--bearing {bearing!r} for the system file {source}: choose one of "
            f"{', '.join(SWAPS)} (rolling-element swaps exist for the paper's SSP only)"
        )
    out = copy.deepcopy(data)
    films = [b for b in out.get("bearings", []) if b.get("model") in FILM_MODELS]
    if not films:
        raise InputError(
            f"--bearing {bearing}: {source} has no film bearing (short, finite, linear) to "
            f"swap; its bearings {', '.join(spring_bearings(data))} are springs with their "
            "own K and C: run it without --bearing"
        )
    model = _SWAP_MODEL[bearing]
    for b in films:
        b["model"] = model
        if model == "linear":
            b["film"] = "short"
        else:
            for key in _FILM_ONLY:
                b.pop(key, None)
    return out


def scale_unbalances(data: dict, scale: float) -> dict:
    """A copy of the data with every wheel's unbalance (kg m) times ``scale`` (>= 0)."""
    if not (math.isfinite(scale) and scale >= 0):
        raise InputError(f"unbalance scale {scale!r} out of range: must be a finite number >= 0")
    out = copy.deepcopy(data)
    for w in out.get("wheels", []):
        if "unbalance" in w:
            w["unbalance"] = float(w["unbalance"]) * scale
    return out


def variant_data(
    data: dict, bearing: str | None = None, unbalance_scale: float = 1.0, source: str = "file"
) -> dict:
    """The data of the variant: bearings swapped (None: as the file), unbalances scaled."""
    if bearing is not None:
        data = swap_bearings(data, bearing, source)
    if unbalance_scale != 1.0:
        data = scale_unbalances(data, unbalance_scale)
    return data


# ---------------------------------------------------------------- TOML out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"a system file value {v!r} is not a finite number")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string (\" \\ \n \uXXXX are TOML escapes too)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def dumps_toml(data: dict) -> str:
    """The TOML text of a system file's data (what :mod:`tomllib` reads back equal):
    top-level values, then tables ([drive]) and arrays of tables ([[bearings]])."""
    lines = []
    tables = []
    for k, v in data.items():
        if isinstance(v, dict) or (
            isinstance(v, list) and v and all(isinstance(x, dict) for x in v)
        ):
            tables.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in tables:
        for entry in [v] if isinstance(v, dict) else v:
            lines.append("")
            lines.append(f"[{_key(k)}]" if isinstance(v, dict) else f"[[{_key(k)}]]")
            lines += [f"{_key(kk)} = {_toml_value(x)}" for kk, x in entry.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- runs


def _cache_root() -> Path:
    return Path(os.environ.get("COSIM_CACHE", Path.home() / ".cache" / "cosim")) / "systems"


def variant_file(
    path: Path | str, bearing: str | None = None, unbalance_scale: float = 1.0
) -> Path:
    """The system file of a variant: ``path`` itself when there is nothing to change, else
    its TOML written once per content into ``$COSIM_CACHE/systems/variants/``."""
    path = Path(path)
    if bearing is None and unbalance_scale == 1.0:
        return path
    data = variant_data(read_data(path), bearing, unbalance_scale, str(path))
    text = (
        f"# {path} with --bearing {bearing or 'as in the file'}, unbalances x "
        f"{unbalance_scale:g} (written by cosim.system_runs)\n" + dumps_toml(data)
    )
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]
    out = _cache_root() / "variants" / f"{data['name']}-{digest}.toml"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    return out


def variant_ssp_path(
    path: Path | str, bearing: str | None = None, unbalance_scale: float = 1.0
) -> Path:
    """The SSP of a variant (built once per content, :func:`cosim.system_cosim.system_ssp_path`)."""
    from cosim.system_cosim import system_ssp_path

    variant = variant_file(path, bearing, unbalance_scale)
    try:
        return system_ssp_path(variant)
    except InputError as err:  # name the user's file and options, not the cache's copy
        if variant == Path(path):
            raise
        swap = bearing or "as in the file"
        label = f"{path} (--bearing {swap}, unbalances x {unbalance_scale:g})"
        raise InputError(str(err).replace(str(variant), label)) from None


def simulate_file(
    path: Path | str,
    out_dir: Path,
    engine: str = "monolithic",
    bearing: str | None = None,
    periods: int = 256,
    speed: float | None = None,
    torque: float | None = None,
    unbalance_scale: float = 1.0,
    coupling: str = "newton",
    tolerance: float = 1e-9,
    speed_profile=None,
) -> dict:
    """Run a system file (a variant of it); writes results.csv and summary.json.

    Args:
        path: the system file. engine: "monolithic" or "cosim" (through its FMUs).
        bearing: None (each bearing as the file gives it) or one of :data:`SWAPS`.
        periods: periods of the fastest mesh. speed, torque: the drive's (rad/s, N m;
            None: the file's). unbalance_scale: factor on every wheel's unbalance.
        coupling, tolerance: the FMU engine's (:func:`cosim.cosimulation.simulate`).
        speed_profile: a run-up's :class:`~cosim.physics.drive.SpeedProfile` (then
            ``speed`` is None), in both engines.

    Returns:
        The summary, with ``bearing_swap`` (None: the file's bearings; then ``bearing``
        is the engine's: "nonlinear" monolithically, the models through the FMUs),
        ``unbalance_scale`` and ``system_file``.
    """
    from cosim.io.results import write_json_atomic

    if engine not in ("monolithic", "cosim"):
        raise InputError(f"engine {engine!r} unknown: choose monolithic or cosim")
    overrides = {k: v for k, v in (("speed", speed), ("torque", torque)) if v is not None}
    if engine == "cosim":
        from cosim.system_cosim import simulate_system_ssp

        summary = simulate_system_ssp(
            variant_ssp_path(path, bearing, unbalance_scale),
            out_dir,
            coupling=coupling,
            periods=periods,
            tolerance=tolerance,
            speed_profile=speed_profile,
            **overrides,
        )
    else:
        from cosim.monolithic import simulate_system
        from cosim.physics.system import parse_system

        path = Path(path)
        # linear: the short films' coefficients about their own static state (today's run)
        swap = "nonlinear" if bearing == "linear" else bearing
        data = variant_data(read_data(path), swap, unbalance_scale, str(path))
        system = parse_system(data, source=str(path), path=path)
        summary = simulate_system(
            system,
            out_dir,
            bearing="linear" if bearing == "linear" else "nonlinear",
            periods=periods,
            overrides=overrides,
            speed_profile=speed_profile,
        )
    if bearing is not None:
        summary["bearing"] = bearing
    summary["bearing_swap"] = bearing
    summary["unbalance_scale"] = unbalance_scale
    summary["system_file"] = str(path)
    write_json_atomic(Path(out_dir) / "summary.json", summary)
    return summary


__all__ = [
    "SWAPS",
    "dumps_toml",
    "read_data",
    "scale_unbalances",
    "simulate_file",
    "spring_bearings",
    "swap_bearings",
    "variant_data",
    "variant_file",
    "variant_ssp_path",
]
