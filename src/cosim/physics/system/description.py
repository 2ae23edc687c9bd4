"""The system file (TOML) → a validated, typed description (no numerics).

:func:`load_system` reads a file, :func:`parse_system` a dict already read;
both return a :class:`SystemDescription` of frozen dataclasses in SI units,
angles in **radians** (the file gives them in degrees). Every fault in the
file gives one message naming the file, the table (``bearings[2] 'b3'``),
the key and the valid range; all messages of a file are collected and raised
together as one :class:`SystemFileError`.

Decisions (documented in docs/guide/system-file.md):

- a ``[[wheels]]`` entry is a gear wheel if a ``[[meshes]]`` entry names it,
  and a plain disc otherwise; a disc must give its ``mass`` (a gear wheel's
  mass and inertias default to its geometry). A wheel named by no mesh is
  therefore not an error in itself; a mesh naming an unknown wheel is.
- the gear train is a tree rooted at the driving shaft: every shaft with a
  wheel in a mesh must be reachable from the driving shaft through meshes,
  and a loop of meshes must place every shaft at one position ("the gear
  train does not close").
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import tomllib

from cosim.errors import InputError
from cosim.limits import (
    MAX_ROLLING_ELEMENTS,
    MAX_SECTION_ELEMENTS,
    MAX_SLICES,
    MAX_SPEED,
    MAX_STEPS_PER_MESH_PERIOD,
)

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

BEARING_MODELS = ("short", "finite", "linear", "spring", "ball", "roller")
FILM_BEARINGS = ("short", "finite", "linear")
#: rolling-element bearings (issue 23): cosim.physics.rolling_bearing
ROLLING_BEARINGS = ("ball", "roller")
NAME = re.compile(r"^[A-Za-z0-9_-]+$")
#: relative tolerance on positions along a shaft and on a closing gear loop
POSITION_TOLERANCE = 1e-9


class SystemFileError(InputError):
    """A system file with faults; ``messages`` holds one line per fault."""

    def __init__(self, messages: list[str]) -> None:
        self.messages = list(messages)
        super().__init__("\n".join(self.messages))


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Material:
    """E (Pa), ν (-), ρ (kg/m³); G = E / (2(1 + ν))."""

    name: str
    youngs_modulus: float
    poisson_ratio: float
    density: float


@dataclass(frozen=True)
class Section:
    """A shaft section: length, outer and bore diameter (m), Timoshenko elements."""

    length: float
    outer_diameter: float
    inner_diameter: float
    elements: int


@dataclass(frozen=True)
class Shaft:
    """A shaft along z from ``z_start`` (m) through its sections, axis at ``position``."""

    name: str
    material: Material
    z_start: float
    sections: tuple[Section, ...]
    position: tuple[float, float] = (0.0, 0.0)  # (x, y) of the axis, m, from the meshes

    @property
    def z_end(self) -> float:
        return self.z_start + sum(s.length for s in self.sections)

    def section_at(self, z: float) -> Section:
        """The section holding z (m); at a step, the one that starts there."""
        z0 = self.z_start
        for s in self.sections:
            if z < z0 + s.length:
                return s
            z0 += s.length
        return self.sections[-1]


@dataclass(frozen=True)
class Wheel:
    """A gear wheel or a disc: centre plane z (m); mass (kg), inertias (kg m²) or None
    (from the gear geometry); unbalance m·e (kg m) at phase (rad)."""

    name: str
    shaft: str
    z: float
    mass: float | None
    polar_inertia: float | None
    diametral_inertia: float | None
    unbalance: float
    unbalance_phase: float


@dataclass(frozen=True)
class Bearing:
    """A bearing at z (m) on a shaft; film data (m, Pa s) or spring K (N/m), C (N s/m)."""

    name: str
    shaft: str
    z: float
    model: str
    diameter: float | None = None
    length: float | None = None
    clearance: float | None = None
    viscosity: float | None = None
    film: str = "short"
    stiffness: tuple[tuple[float, float], tuple[float, float]] | None = None
    damping: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    axial_stiffness: float | None = None
    mount: str | None = None  # the [[mounts]] pedestal it sits on (None: rigid ground)
    #: finite film (and linear with film "finite"): axial oil-feed grooves (issue 23),
    #: cosim.physics.finite_bearing.Groove (angles in rad, pressure Pa)
    grooves: tuple = ()
    #: ball / roller (issue 23): the cosim.physics.rolling_bearing.RollingBearing
    rolling: object | None = None
    cage_angle: float = 0.0  # rad, element 0 from +x at t = 0 (ball / roller)


@dataclass(frozen=True)
class Mount:
    """A pedestal (housing body) under one or more bearings (issue 20): its mass (kg)
    moves in x and y on springs (N/m) and dashpots (N s/m) to ground."""

    name: str
    mass: float
    stiffness: tuple[float, float]  # (kx, ky) N/m
    damping: tuple[float, float] = (0.0, 0.0)  # (cx, cy) N s/m


@dataclass(frozen=True)
class MeshStiffness:
    """``kind`` "iso6336" (value None), "mean" (N/m), "single" (N/m per m, c') or
    "lumped" (N/m: the mean stiffness as one point spring at the mid-plane, no tilt
    stiffness; like a lumped mesh spring along the line of action)."""

    kind: str = "iso6336"
    value: float | None = None


@dataclass(frozen=True)
class Mesh:
    """A spur or helical mesh: [driving, driven] wheels, gear data (m, rad), placement
    angle (rad). helix_angle (rad, 0 = spur) and hand (of the driving wheel); for a
    helical mesh module and pressure_angle are the normal values."""

    name: str
    wheels: tuple[str, str]
    teeth: tuple[int, int]
    module: float
    pressure_angle: float
    face_widths: tuple[float, float]
    profile_shifts: tuple[float, float]
    addendum: float
    dedendum: float
    centre_distance: float | None
    angle: float
    stiffness: MeshStiffness = field(default_factory=MeshStiffness)
    slices: int = 20
    tip_relief: float = 0.0
    tip_relief_length: float = 0.0
    helix_angle: float = 0.0
    hand: str = "right"


@dataclass(frozen=True)
class Coupling:
    """A torsional spring to ground at z (m): N m/rad, N m s/rad."""

    name: str
    shaft: str
    z: float
    torsional_stiffness: float
    torsional_damping: float


@dataclass(frozen=True)
class Drive:
    """The driving shaft; input torque at z (m); speed (rad/s, > 0), torque (N m)."""

    shaft: str
    z: float
    speed: float
    torque: float


@dataclass(frozen=True)
class Load:
    """Where the balancing load torque is taken: shaft, z (m)."""

    shaft: str
    z: float


@dataclass(frozen=True)
class Solver:
    steps_per_mesh_period: int = 32
    damping_ratio: float = 0.03
    gravity: bool = False


@dataclass(frozen=True)
class SystemDescription:
    """The whole file, validated. ``path`` is the file it came from (or None)."""

    name: str
    description: str
    materials: tuple[Material, ...]
    shafts: tuple[Shaft, ...]
    wheels: tuple[Wheel, ...]
    bearings: tuple[Bearing, ...]
    meshes: tuple[Mesh, ...]
    couplings: tuple[Coupling, ...]
    drive: Drive
    load: Load
    solver: Solver
    path: Path | None = None
    mounts: tuple[Mount, ...] = ()

    def shaft(self, name: str) -> Shaft:
        return next(s for s in self.shafts if s.name == name)

    def wheel(self, name: str) -> Wheel:
        return next(w for w in self.wheels if w.name == name)

    def shaft_index(self, name: str) -> int:
        return [s.name for s in self.shafts].index(name)


# ------------------------------------------------------------------------ reading


class _Faults:
    def __init__(self, source: str) -> None:
        self.source = source
        self.messages: list[str] = []

    def add(self, where: str, message: str) -> None:
        self.messages.append(f"{self.source}: {where}: {message}")


_MISSING = object()


class _Table:
    """One table of the file: typed reads that record faults and track used keys."""

    def __init__(self, faults: _Faults, where: str, data, known: tuple[str, ...]) -> None:
        self.faults, self.where = faults, where
        self.data = data if isinstance(data, dict) else {}
        if not isinstance(data, dict):
            faults.add(where, f"must be a table, got {type(data).__name__}")
        for key in self.data:
            if key not in known:
                faults.add(where, f"unknown key {key!r} (known keys: {', '.join(known)})")

    def fault(self, key: str, message: str) -> None:
        self.faults.add(f"{self.where}, key {key!r}", message)

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key, unit, low=None, high=None, *, low_open=True, high_open=True,
               default=_MISSING):  # fmt: skip
        """A finite float in the range (low, high) (open/closed by low_open, high_open).
        A length (unit m) is within ±limits.MAX_LENGTH where no bound is given."""
        if unit == "m":
            from cosim.limits import MAX_LENGTH

            if high is None:
                high, high_open = MAX_LENGTH, False
            if low is None:
                low, low_open = -MAX_LENGTH, False
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                self.fault(key, f"is required ({_range(unit, low, high, low_open, high_open)})")
                return None
            return default
        return self._check_number(key, value, unit, low, high, low_open, high_open)

    def _check_number(self, key, value, unit, low, high, low_open, high_open):
        valid = _range(unit, low, high, low_open, high_open)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fault(key, f"must be a number ({valid}), got {value!r}")
            return None
        value = float(value)
        ok = math.isfinite(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value < high if high_open else value <= high
        if not ok:
            self.fault(key, f"= {value!r} is out of range: must be {valid}")
            return None
        return value

    def integer(self, key, low, high=None, default=_MISSING):
        """An integer in [low, high] (high None: no upper bound)."""
        valid = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high:,}]"
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                self.fault(key, f"is required ({valid})")
                return None
            return default
        bad = isinstance(value, bool) or not isinstance(value, int) or value < low
        if bad or (high is not None and value > high):
            self.fault(key, f"= {value!r} is out of range: must be {valid}")
            return None
        return value

    def string(self, key, choices=None, default=_MISSING, pattern=None):
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                self.fault(key, "is required (a string)")
                return None
            return default
        if not isinstance(value, str):
            self.fault(key, f"must be a string, got {value!r}")
            return None
        if choices is not None and value not in choices:
            self.fault(key, f"= {value!r} is unknown: choose one of {', '.join(choices)}")
            return None
        if pattern is not None and not pattern.match(value):
            self.fault(key, f"= {value!r} must match {pattern.pattern}")
            return None
        return value

    def boolean(self, key, default):
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            self.fault(key, f"must be true or false, got {value!r}")
            return default
        return value

    def pair(self, key, unit, low=None, high=None, *, low_open=True, kind=float):
        """Two numbers (or integers >= low when kind is int)."""
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            self.fault(key, "is required (a list of two values: [driving, driven])")
            return None
        if not isinstance(value, list) or len(value) != 2:
            self.fault(key, f"must be a list of two values [driving, driven], got {value!r}")
            return None
        if kind is int:
            if not all(isinstance(v, int) and not isinstance(v, bool) and v >= low for v in value):
                self.fault(key, f"= {value!r} is out of range: must be two integers >= {low}")
                return None
            return tuple(value)
        out = [self._check_number(key, v, unit, low, high, low_open, True) for v in value]
        return None if None in out else tuple(out)

    def matrix(self, key, unit, default=_MISSING):
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                self.fault(key, f"is required (a 2x2 matrix [[xx, xy], [yx, yy]], {unit})")
                return None
            return default
        ok = isinstance(value, list) and len(value) == 2 and all(
            isinstance(r, list) and len(r) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in r
            ) for r in value
        )  # fmt: skip
        if not ok:
            self.fault(key, f"must be a 2x2 matrix of finite numbers [[xx, xy], [yx, yy]] "
                            f"({unit}), got {value!r}")  # fmt: skip
            return None
        return tuple(tuple(float(v) for v in r) for r in value)


def _range(unit, low, high, low_open, high_open) -> str:
    if low is not None and high is not None:
        lb, hb = ("(" if low_open else "["), (")" if high_open else "]")
        return f"in {lb}{low:g}, {high:g}{hb} {unit}".rstrip()
    if low is not None:
        return f"{'>' if low_open else '>='} {low:g} {unit}".rstrip()
    if high is not None:
        return f"{'<' if high_open else '<='} {high:g} {unit}".rstrip()
    return f"a finite number {unit}".rstrip()


TOP_KEYS = ("name", "description", "materials", "shafts", "wheels", "bearings", "meshes",
            "couplings", "drive", "load", "solver", "mounts")  # fmt: skip
MATERIAL_KEYS = ("name", "youngs_modulus", "poisson_ratio", "shear_modulus", "density")
SHAFT_KEYS = ("name", "material", "z_start", "sections")
SECTION_KEYS = ("length", "outer_diameter", "inner_diameter", "elements", "element_size")
WHEEL_KEYS = ("name", "shaft", "z", "mass", "polar_inertia", "diametral_inertia", "unbalance",
              "unbalance_phase")  # fmt: skip
BEARING_KEYS = ("name", "shaft", "z", "model", "diameter", "length", "clearance", "viscosity",
                "film", "stiffness", "damping", "axial_stiffness", "mount", "grooves",
                "elements", "element_diameter", "pitch_diameter", "contact_angle",
                "contact_stiffness", "contact_damping", "roller_length", "inner_conformity",
                "outer_conformity", "youngs_modulus", "poisson_ratio",
                "cage_angle")  # fmt: skip
#: the keys of a ball / roller bearing beyond name, shaft, z, model, axial_stiffness, mount
ROLLING_KEYS = ("elements", "element_diameter", "pitch_diameter", "contact_angle", "clearance",
                "contact_stiffness", "contact_damping", "roller_length", "inner_conformity",
                "outer_conformity", "youngs_modulus", "poisson_ratio", "cage_angle")  # fmt: skip
GROOVE_KEYS = ("angle", "width", "pressure", "length")
MOUNT_KEYS = ("name", "mass", "stiffness", "damping")
MESH_KEYS = ("name", "wheels", "teeth", "module", "pressure_angle", "face_widths",
             "profile_shifts", "addendum", "dedendum", "centre_distance", "angle", "stiffness",
             "slices", "tip_relief", "tip_relief_length", "helix_angle", "hand")  # fmt: skip
COUPLING_KEYS = ("name", "shaft", "z", "torsional_stiffness", "torsional_damping")
DRIVE_KEYS = ("shaft", "z", "speed", "torque")
LOAD_KEYS = ("shaft", "z")
SOLVER_KEYS = ("steps_per_mesh_period", "damping_ratio", "gravity")


def load_system(path: str | Path) -> SystemDescription:
    """Read and validate a system file (TOML).

    Raises:
        SystemFileError: the file is missing, not TOML, or has faults (all listed).
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise SystemFileError([f"{path}: cannot read the system file ({err.strerror})"]) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise SystemFileError([f"{path}: not a valid TOML file: {err}"]) from None
    return parse_system(data, source=str(path), path=path)


def parse_system(data: dict, source: str = "<system>", path: Path | None = None):
    """Validate the dict of a system file; see :func:`load_system`."""
    faults = _Faults(source)
    top = _Table(faults, "top level", data, TOP_KEYS)
    name = top.string("name", pattern=NAME)
    description = top.string("description", default="")

    def array(key: str, required: bool = True) -> list:
        value = data.get(key, [])
        if not isinstance(value, list):
            faults.add(key, f"must be an array of tables ([[{key}]]), got {type(value).__name__}")
            return []
        if required and not value:
            faults.add(key, f"at least one [[{key}]] table is required")
        return value

    def label(key: str, i: int, raw) -> str:
        n = raw.get("name") if isinstance(raw, dict) else None
        return f"{key}[{i}]" + (f" {n!r}" if isinstance(n, str) else "")

    def unique(key: str, items) -> None:
        seen = set()
        for i, it in enumerate(items):
            if it is not None and it.name in seen:
                faults.add(f"{key}[{i}] {it.name!r}", f"duplicate name {it.name!r}")
            if it is not None:
                seen.add(it.name)

    materials = []
    for i, raw in enumerate(array("materials")):
        t = _Table(faults, label("materials", i, raw), raw, MATERIAL_KEYS)
        e = t.number("youngs_modulus", "Pa", 0)
        if t.has("poisson_ratio") and t.has("shear_modulus"):
            t.fault("shear_modulus", "give poisson_ratio or shear_modulus, not both")
            nu = None
        elif t.has("shear_modulus"):
            g = t.number("shear_modulus", "Pa", 0)
            nu = None if g is None or e is None else e / (2 * g) - 1
            if nu is not None and not -1 < nu < 0.5:
                t.fault("shear_modulus", f"gives poisson_ratio E/(2G) - 1 = {nu:.4g}, outside "
                                         "(-1, 0.5)")  # fmt: skip
                nu = None
        else:
            nu = t.number("poisson_ratio", "", -1, 0.5, default=0.3)
        materials.append(_build(Material, t.string("name", pattern=NAME), e, nu,
                                t.number("density", "kg/m3", 0)))  # fmt: skip
    unique("materials", materials)
    by_material = {m.name: m for m in materials if m is not None}

    shafts = []
    for i, raw in enumerate(array("shafts")):
        t = _Table(faults, label("shafts", i, raw), raw, SHAFT_KEYS)
        sname = t.string("name", pattern=NAME)
        mname = t.string("material")
        material = by_material.get(mname)
        if mname is not None and material is None and by_material:
            t.fault("material", f"= {mname!r} names no [[materials]] entry "
                                f"(have: {', '.join(by_material)})")  # fmt: skip
        z_start = t.number("z_start", "m", default=0.0)
        raw_sections = t.data.get("sections", _MISSING)
        sections = []
        if not isinstance(raw_sections, list) or not raw_sections:
            t.fault("sections", "is required: a non-empty list of {length, outer_diameter, "
                                "inner_diameter, elements} tables")  # fmt: skip
        else:
            for j, rs in enumerate(raw_sections):
                st = _Table(faults, f"{t.where}, sections[{j}]", rs, SECTION_KEYS)
                length = st.number("length", "m", 0)
                do = st.number("outer_diameter", "m", 0)
                di = st.number("inner_diameter", "m", 0, low_open=False, default=0.0)
                if do is not None and di is not None and di >= do:
                    st.fault("inner_diameter", f"= {di!r} must be < outer_diameter = {do!r} m")
                    di = None
                if st.has("elements") and st.has("element_size"):
                    st.fault("element_size", "give elements or element_size, not both")
                    n = None
                elif st.has("element_size"):
                    size = st.number("element_size", "m", 0)
                    n = None if size is None or length is None else max(
                        1, math.ceil(length / size - 1e-9))  # fmt: skip
                    if n is not None and n > MAX_SECTION_ELEMENTS:
                        st.fault("element_size", f"= {size!r} m makes {n:,} elements of "
                                 f"the {length:g} m section, beyond "
                                 f"{MAX_SECTION_ELEMENTS:,}")  # fmt: skip
                        n = None
                else:
                    n = st.integer("elements", 1, MAX_SECTION_ELEMENTS, default=8)
                sections.append(_build(Section, length, do, di, n))
        ok = None not in sections and sections
        shafts.append(_build(Shaft, sname, material, z_start, tuple(sections) if ok else None))
    unique("shafts", shafts)
    by_shaft = {s.name: s for s in shafts if s is not None}

    def station(t: _Table, key_shaft="shaft", key_z="z", default_z=_MISSING):
        """(shaft name, z) with z checked inside the shaft."""
        sname = t.string(key_shaft)
        shaft = by_shaft.get(sname)
        if sname is not None and shaft is None and by_shaft:
            t.fault(key_shaft, f"= {sname!r} names no [[shafts]] entry "
                               f"(have: {', '.join(by_shaft)})")  # fmt: skip
        if default_z is not _MISSING and shaft is not None and default_z is None:
            default_z = shaft.z_start
        z = t.number(key_z, "m", default=default_z)
        if shaft is not None and z is not None:
            tol = POSITION_TOLERANCE * max(1.0, abs(shaft.z_end))
            if not shaft.z_start - tol <= z <= shaft.z_end + tol:
                t.fault(key_z, f"= {z!r} m is outside shaft {sname!r}: must be in "
                               f"[{shaft.z_start:g}, {shaft.z_end:g}] m")  # fmt: skip
                z = None
        return sname if shaft is not None else None, z

    wheels = []
    for i, raw in enumerate(array("wheels", required=False)):
        t = _Table(faults, label("wheels", i, raw), raw, WHEEL_KEYS)
        wname = t.string("name", pattern=NAME)
        sname, z = station(t)
        optional = [
            t.number("mass", "kg", 0, default=None),
            t.number("polar_inertia", "kg m2", 0, low_open=False, default=None),
            t.number("diametral_inertia", "kg m2", 0, low_open=False, default=None),
        ]
        required = [wname, sname, z,
                    t.number("unbalance", "kg m", 0, low_open=False, default=0.0),
                    _radians(t.number("unbalance_phase", "degrees", default=0.0))]  # fmt: skip
        wheels.append(None if None in required else Wheel(*required[:3], *optional,
                                                          *required[3:]))  # fmt: skip
    unique("wheels", wheels)
    by_wheel = {w.name: w for w in wheels if w is not None}

    mounts, raw_mounts = [], array("mounts", required=False)
    for i, raw in enumerate(raw_mounts):
        t = _Table(faults, label("mounts", i, raw), raw, MOUNT_KEYS)
        mounts.append(_build(
            Mount, t.string("name", pattern=NAME), t.number("mass", "kg", 0),
            _xy(t, "stiffness", "N/m", low_open=True),
            _xy(t, "damping", "N s/m", low_open=False, default=(0.0, 0.0)),
        ))  # fmt: skip
    unique("mounts", mounts)
    by_mount = {m.name: m for m in mounts if m is not None}
    mount_labels = {m.name: label("mounts", i, raw) for i, (m, raw) in
                    enumerate(zip(mounts, raw_mounts, strict=True)) if m is not None}  # fmt: skip
    used_mounts = set()

    bearings = []
    for i, raw in enumerate(array("bearings")):
        t = _Table(faults, label("bearings", i, raw), raw, BEARING_KEYS)
        bname = t.string("name", pattern=NAME)
        sname, z = station(t)
        model = t.string("model", choices=BEARING_MODELS)
        film_keys = ("diameter", "length", "clearance", "viscosity")
        spring_keys = ("stiffness", "damping")
        kw = {}
        if model not in ROLLING_BEARINGS:
            for k in ROLLING_KEYS:
                if k != "clearance" and t.has(k):
                    t.fault(k, f"is for models 'ball' and 'roller' only (this bearing is "
                               f"{model!r})")  # fmt: skip
        if model == "finite" or (model == "linear" and t.data.get("film") == "finite"):
            kw["grooves"] = _grooves(t)
        elif t.has("grooves"):
            t.fault("grooves", "is for model 'finite' (or 'linear' with film = \"finite\") "
                               f"only (this bearing is {model!r})")  # fmt: skip
        if model in ROLLING_BEARINGS:
            for k in ("diameter", "length", "viscosity", "film", "stiffness", "damping"):
                if t.has(k):
                    t.fault(k, f"is not a key of a rolling-element bearing ({model!r}): its "
                               f"keys are {', '.join(ROLLING_KEYS)}")  # fmt: skip
            kw["rolling"], kw["cage_angle"] = _rolling(t, model)
            kw["clearance"] = None if kw["rolling"] is None else kw["rolling"].clearance
        elif model in FILM_BEARINGS:
            for k in film_keys:
                kw[k] = t.number(k, {"viscosity": "Pa s"}.get(k, "m"), 0)
            if model == "linear":
                kw["film"] = t.string("film", choices=("short", "finite"), default="short")
            elif t.has("film"):
                t.fault("film", f"is for model 'linear' only (this bearing is {model!r})")
            for k in spring_keys:
                if t.has(k):
                    t.fault(k, f"is for model 'spring' only (this bearing is {model!r})")
            if (
                kw["clearance"] is not None
                and kw["diameter"] is not None
                and (kw["clearance"] >= kw["diameter"] / 2)
            ):
                t.fault("clearance", "must be < diameter / 2 m")
                kw["clearance"] = None
        elif model == "spring":
            kw["stiffness"] = t.matrix("stiffness", "N/m")
            kw["damping"] = t.matrix("damping", "N s/m", default=((0.0, 0.0), (0.0, 0.0)))
            for k in (*film_keys, "film"):
                if t.has(k):
                    t.fault(k, "is for the film models (short, finite, linear), not 'spring'")
        kw["axial_stiffness"] = t.number("axial_stiffness", "N/m", 0, default=None)
        kw["mount"] = t.string("mount", default=None)
        if kw["mount"] is not None:
            used_mounts.add(kw["mount"])
            if kw["mount"] not in by_mount:
                have = ", ".join(by_mount) if by_mount else "none: add a [[mounts]] table"
                t.fault("mount", f"= {kw['mount']!r} names no valid [[mounts]] entry "
                                 f"(have: {have})")  # fmt: skip
                kw["mount"] = 0  # marks the bearing invalid below
        required = ("rolling",) if model in ROLLING_BEARINGS else (*film_keys, "stiffness")
        bearings.append(None if None in (bname, sname, z, model) or None in (
            kw.get(k, 0) for k in (*required, "grooves")) or kw["mount"] == 0 else Bearing(
            bname, sname, z, model, **kw))  # fmt: skip
    unique("bearings", bearings)
    for mname, where in mount_labels.items():
        if mname not in used_mounts:
            faults.add(where, f"no bearing sits on mount {mname!r}: give a bearing "
                              f"mount = {mname!r} or remove the [[mounts]] table")  # fmt: skip

    meshes = []
    for i, raw in enumerate(array("meshes", required=False)):
        t = _Table(faults, label("meshes", i, raw), raw, MESH_KEYS)
        mname = t.string("name", pattern=NAME)
        names = t.data.get("wheels")
        pair_ok = (isinstance(names, list) and len(names) == 2
                   and all(isinstance(n, str) for n in names))  # fmt: skip
        if not pair_ok:
            t.fault("wheels", f"must be two wheel names [driving, driven], got {names!r}")
            names = None
        else:
            for n in names:
                if n not in by_wheel:
                    t.fault("wheels", f"{n!r} names no valid [[wheels]] entry")
            if not all(n in by_wheel for n in names):
                names = None
            else:
                s1, s2 = by_wheel[names[0]].shaft, by_wheel[names[1]].shaft
                if s1 == s2:
                    t.fault("wheels", f"{names[0]!r} and {names[1]!r} are both on shaft {s1!r}: "
                                      "a mesh joins wheels on different shafts")  # fmt: skip
                    names = None
        teeth = t.pair("teeth", "", 5, kind=int)
        module = t.number("module", "m", 0)
        alpha = t.number("pressure_angle", "degrees", 0, 45, default=20.0)
        widths = t.pair("face_widths", "m", 0)
        shifts = t.pair("profile_shifts", "", -2, 2, low_open=False) if t.has(
            "profile_shifts") else (0.0, 0.0)  # fmt: skip
        addendum = t.number("addendum", "x module", 0, default=1.0)
        dedendum = t.number("dedendum", "x module", 0, default=1.25)
        centre = t.number("centre_distance", "m", 0, default=None)
        angle = t.number("angle", "degrees", default=0.0)
        stiffness = _mesh_stiffness(t)
        slices = t.integer("slices", 1, MAX_SLICES, default=20)
        if stiffness is not None and stiffness.kind == "lumped":
            if t.has("slices") and slices != 1:
                t.fault("slices", "a lumped mesh stiffness is one point at the mid-plane: "
                                  "leave slices out (or 1)")  # fmt: skip
            slices = 1
        relief = t.number("tip_relief", "m", 0, low_open=False, default=0.0)
        relief_length = t.number("tip_relief_length", "m", 0, low_open=False, default=0.0)
        if relief and not relief_length:
            t.fault("tip_relief_length", "must be > 0 m when tip_relief > 0")
        helix = t.number("helix_angle", "degrees", 0, 45, low_open=False, default=0.0)
        hand = t.string("hand", choices=("right", "left"), default="right")
        values = (mname, names, teeth, module, alpha, widths, shifts, addendum, dedendum,
                  angle, stiffness, slices, relief, relief_length)  # fmt: skip
        if None in values:
            meshes.append(None)
            continue
        mesh = Mesh(mname, tuple(names), teeth, module, _radians(alpha), widths, shifts,
                    addendum, dedendum, centre, _radians(angle), stiffness, slices, relief,
                    relief_length, helix_angle=_radians(helix) if helix is not None else 0.0,
                    hand=hand or "right")  # fmt: skip
        message = _gear_check(mesh)
        if message:
            t.fault("teeth", message)
            mesh = None
        meshes.append(mesh)
    unique("meshes", meshes)

    couplings = []
    for i, raw in enumerate(array("couplings", required=False)):
        t = _Table(faults, label("couplings", i, raw), raw, COUPLING_KEYS)
        cname = t.string("name", pattern=NAME, default=f"coupling{i + 1}")
        sname, z = station(t)
        couplings.append(_build(
            Coupling, cname, sname, z, t.number("torsional_stiffness", "N m/rad", 0),
            _no_damping(t),
        ))  # fmt: skip

    unique("couplings", couplings)

    def single(key: str, known) -> _Table:
        raw = data.get(key, _MISSING)
        if raw is _MISSING and key != "solver":
            faults.add(f"[{key}]", f"the [{key}] table is required")
        return _Table(faults, f"[{key}]", {} if raw is _MISSING else raw, known)

    t = single("drive", DRIVE_KEYS)
    sname, z = station(t, default_z=None)
    drive = _build(
        Drive,
        sname,
        z,
        t.number("speed", "rad/s", 0, MAX_SPEED, high_open=False),
        t.number("torque", "N m", 0),
    )
    t = single("load", LOAD_KEYS)
    sname, z = station(t, default_z=None)
    load = _build(Load, sname, z)
    t = single("solver", SOLVER_KEYS)
    solver = Solver(
        t.integer("steps_per_mesh_period", 2, MAX_STEPS_PER_MESH_PERIOD, default=32),
        t.number("damping_ratio", "", 0, 1, low_open=False, default=0.03),
        t.boolean("gravity", False),
    )
    if None in (solver.steps_per_mesh_period, solver.damping_ratio):
        solver = None

    if not faults.messages:
        shafts = _place_shafts(faults, shafts, by_wheel, meshes, drive)
    if not faults.messages:
        _check_topology(faults, shafts, wheels, bearings, meshes, by_wheel, drive, load)
    if faults.messages:
        raise SystemFileError(faults.messages)
    return SystemDescription(
        name, description, tuple(materials), tuple(shafts), tuple(wheels), tuple(bearings),
        tuple(meshes), tuple(couplings), drive, load, solver, path, tuple(mounts),
    )  # fmt: skip


def _xy(t: _Table, key: str, unit: str, *, low_open: bool, default=_MISSING):
    """[x, y]: two finite numbers > 0 (``low_open``) or >= 0, in ``unit``."""
    valid = f"{'>' if low_open else '>='} 0 {unit}"
    value = t.data.get(key, _MISSING)
    if value is _MISSING:
        if default is _MISSING:
            t.fault(key, f"is required: [x, y], two numbers {valid} (to ground in x and y)")
            return None
        return default
    if not isinstance(value, list) or len(value) != 2:
        t.fault(key, f"must be [x, y], two numbers {valid} (to ground in x and y), got {value!r}")
        return None
    out = [t._check_number(key, v, unit, 0, None, low_open, True) for v in value]
    return None if None in out else tuple(out)


def _grooves(t: _Table):
    """``grooves = [{angle, width, pressure, length}, ...]`` (deg, deg, Pa, over L) as
    checked :class:`~cosim.physics.finite_bearing.Groove` instances (None on a fault)."""
    from cosim.fmi.ports import MAX_GROOVES
    from cosim.physics.finite_bearing import DEFAULT_SUPPLIED_LENGTH, Groove, check_grooves

    value = t.data.get("grooves", [])
    if not isinstance(value, list):
        t.fault("grooves", "must be a list of groove tables [{ angle = 90.0, width = 20.0, "
                           f"pressure = 0.0 }}, ...], got {value!r}")  # fmt: skip
        return None
    if len(value) > MAX_GROOVES:
        t.fault("grooves", f"has {len(value)} grooves: at most {MAX_GROOVES} (the "
                           "FiniteJournalBearing FMU's groove1_* .. groove4_*)")  # fmt: skip
        return None
    out, ok = [], True
    for j, raw in enumerate(value):
        g = _Table(t.faults, f"{t.where}, grooves[{j}]", raw, GROOVE_KEYS)
        angle = g.number("angle", "degrees")
        width = g.number("width", "degrees", 0, 180, high_open=False, default=20.0)
        pressure = g.number("pressure", "Pa (gauge)", 0, low_open=False, default=0.0)
        length = g.number("length", "(over the bearing length)", 0, 1, high_open=False,
                          default=None)  # fmt: skip
        if None in (angle, width, pressure) or not isinstance(raw, dict):
            ok = False
            continue
        if pressure > 0 and length == 1.0:
            g.fault("length", f"= 1 with pressure = {pressure:g} Pa: a supplied groove must "
                    "stop short of the bearing ends (the oil would pour straight out of them): "
                    f"give length < 1 (default {DEFAULT_SUPPLIED_LENGTH:g})")  # fmt: skip
            ok = False
            continue
        out.append(Groove(math.radians(angle), math.radians(width), pressure, length))
    if not ok:
        return None
    try:
        return check_grooves(out)
    except InputError as err:
        t.fault("grooves", str(err))
        return None


def _rolling(t: _Table, model: str):
    """The :class:`~cosim.physics.rolling_bearing.RollingBearing` of a ball / roller
    bearing's keys and its cage angle at t = 0 (rad); (None, 0) on a fault."""
    from cosim.physics.rolling_bearing import RollingBearing

    z = t.integer("elements", 3, MAX_ROLLING_ELEMENTS)
    d = t.number("element_diameter", "m", 0)
    dp = t.number("pitch_diameter", "m", 0)
    if d is not None and dp is not None and not dp > d:
        t.fault("pitch_diameter", f"= {dp!r} m must be > element_diameter = {d!r} m")
        dp = None
    alpha = t.number("contact_angle", "degrees", 0, 90, low_open=False, default=0.0)
    bound = d if d is not None else math.inf
    c_r = t.number("clearance", "m", default=0.0)
    if c_r is not None and not abs(c_r) < bound:
        t.fault("clearance", f"= {c_r!r} m is out of range: the radial play must be in "
                             f"(-{bound:g}, {bound:g}) m (|clearance| < element_diameter; "
                             "< 0 = preload)")  # fmt: skip
        c_r = None
    k_n = t.number("contact_stiffness", "N/m^1.5 (ball) or N/m^(10/9) (roller)", 0,
                   default=0.0)  # fmt: skip
    c_d = t.number("contact_damping", "N s/m", 0, low_open=False, default=0.0)
    if model == "ball":
        if t.has("roller_length"):
            t.fault("roller_length", "is for model 'roller' only (this bearing is 'ball')")
        length = 0.0
        fi = t.number("inner_conformity", "(groove radius / ball diameter)", 0.5, 1,
                      default=0.52)  # fmt: skip
        fo = t.number("outer_conformity", "(groove radius / ball diameter)", 0.5, 1,
                      default=0.52)  # fmt: skip
    else:
        for k in ("inner_conformity", "outer_conformity"):
            if t.has(k):
                t.fault(k, "is for model 'ball' only (this bearing is 'roller')")
        fi = fo = 0.52
        if t.has("roller_length") or not k_n:
            length = t.number("roller_length", "m", 0, default=None)
            if length is None and not t.has("roller_length"):
                t.fault("roller_length", "is required (m, > 0) when contact_stiffness is "
                        "not given (Palmgren's line contact from the length)")  # fmt: skip
        else:
            length = 0.0
    e = t.number("youngs_modulus", "Pa", 0, default=2.08e11)
    nu = t.number("poisson_ratio", "", -1, 0.5, default=0.3)
    cage = t.number("cage_angle", "degrees", default=0.0)
    values = (z, d, dp, alpha, c_r, k_n, c_d, length, fi, fo, e, nu, cage)
    if None in values:
        return None, 0.0
    try:
        bearing = RollingBearing(
            kind=model, elements=z, element_diameter=d, pitch_diameter=dp,
            contact_angle=math.radians(alpha), clearance=c_r, contact_stiffness=k_n,
            contact_damping=c_d, roller_length=length, inner_conformity=fi,
            outer_conformity=fo, youngs_modulus=e, poisson_ratio=nu,
        )  # fmt: skip
    except InputError as err:  # pragma: no cover - the ranges above are the bearing's
        t.fault("model", str(err))
        return None, 0.0
    return bearing, math.radians(cage)


def _no_damping(t: _Table) -> float | None:
    """A coupling's torsional damping: only 0 N m s/rad (a damper outside the modal
    damping is not modelled yet)."""
    value = t.number("torsional_damping", "N m s/rad", 0, low_open=False, default=0.0)
    if value:
        t.fault(
            "torsional_damping",
            f"= {value!r} N m s/rad is not modelled yet: only 0 is accepted "
            "(the modal damping_ratio damps the couplings)",
        )
        return None
    return value


def _build(cls, *values):
    return None if any(v is None for v in values) else cls(*values)


def _radians(deg):
    return None if deg is None else math.radians(deg)


def _mesh_stiffness(t: _Table) -> MeshStiffness | None:
    value = t.data.get("stiffness", "iso6336")
    if value == "iso6336":
        return MeshStiffness()
    if isinstance(value, dict) and len(value) == 1:
        ((kind, v),) = value.items()
        if kind in ("mean", "single", "lumped") and isinstance(v, (int, float)) and not isinstance(
            v, bool) and math.isfinite(v) and v > 0:  # fmt: skip
            return MeshStiffness(kind, float(v))
    t.fault("stiffness", "must be \"iso6336\", { mean = k } (N/m, > 0), { single = c } "
                         "(N/m per m of face width, > 0) or { lumped = k } (N/m, > 0), got "
                         f"{value!r}")  # fmt: skip
    return None


def _gear_check(mesh: Mesh) -> str | None:
    """The gear pair's own geometry checks at the centre distance (None: it meshes)."""
    from cosim.physics.gear import SpurGearPair

    try:
        SpurGearPair(**_pair_kwargs(mesh))
    except InputError as err:
        at = (f"centre_distance = {mesh.centre_distance!r} m" if mesh.centre_distance
              else "the reference centre distance")  # fmt: skip
        return f"teeth {list(mesh.teeth)} cannot mesh at {at}: {err}"
    return None


def reference_centre_distance(mesh: Mesh) -> float:
    """(z1 + z2) m / 2 + (x1 + x2) m (m): SpurGearPair's default centre distance."""
    pair = _pair_kwargs(mesh)
    from cosim.physics.gear import SpurGearPair

    return SpurGearPair(**{**pair, "centre_distance": None}).centre_distance


def _pair_kwargs(mesh: Mesh) -> dict:
    return dict(
        teeth_pinion=mesh.teeth[0], teeth_gear=mesh.teeth[1], module=mesh.module,
        pressure_angle=mesh.pressure_angle, face_width_pinion=mesh.face_widths[0],
        face_width_gear=mesh.face_widths[1], profile_shift_pinion=mesh.profile_shifts[0],
        profile_shift_gear=mesh.profile_shifts[1], addendum_coefficient=mesh.addendum,
        dedendum_coefficient=mesh.dedendum, centre_distance=mesh.centre_distance,
        helix_angle=mesh.helix_angle, hand=mesh.hand,
    )  # fmt: skip


def _place_shafts(faults: _Faults, shafts, by_wheel, meshes, drive) -> list[Shaft]:
    """Axis positions from the driving shaft through the meshes (a tree or closing loops)."""
    from dataclasses import replace

    pos = {drive.shaft: (0.0, 0.0)}
    todo = list(meshes)
    progress = True
    while todo and progress:
        progress = False
        for mesh in list(todo):
            s1, s2 = (by_wheel[w].shaft for w in mesh.wheels)
            if s1 not in pos and s2 not in pos:
                continue
            a = mesh.centre_distance
            if a is None:
                a = reference_centre_distance(mesh)
            dx, dy = a * math.cos(mesh.angle), a * math.sin(mesh.angle)
            todo.remove(mesh)
            progress = True
            if s1 in pos and s2 in pos:
                x, y = pos[s1][0] + dx, pos[s1][1] + dy
                if math.hypot(x - pos[s2][0], y - pos[s2][1]) > POSITION_TOLERANCE * a:
                    faults.add(f"meshes {mesh.name!r}", "the gear train does not close: this mesh "
                               f"puts shaft {s2!r} at ({x:.6g}, {y:.6g}) m, the other meshes at "
                               f"({pos[s2][0]:.6g}, {pos[s2][1]:.6g}) m")  # fmt: skip
            elif s1 in pos:
                pos[s2] = (pos[s1][0] + dx, pos[s1][1] + dy)
            else:
                pos[s1] = (pos[s2][0] - dx, pos[s2][1] - dy)
    for s in shafts:
        if s.name not in pos:
            faults.add(f"shafts {s.name!r}", "the gear train does not close: no chain of meshes "
                       f"connects this shaft to the driving shaft {drive.shaft!r}")  # fmt: skip
    return [replace(s, position=pos.get(s.name, (0.0, 0.0))) for s in shafts]


def gear_chain(meshes, by_wheel, drive_shaft: str) -> list:
    """The meshes in power-flow order from the driving shaft (a chain), or the first fault."""
    chain, shaft, left = [], drive_shaft, list(meshes)
    while left:
        out = [m for m in left if by_wheel[m.wheels[0]].shaft == shaft]
        if len(out) != 1:
            return chain
        chain.append(out[0])
        left.remove(out[0])
        shaft = by_wheel[out[0].wheels[1]].shaft
    return chain


def _check_topology(faults, shafts, wheels, bearings, meshes, by_wheel, drive, load) -> None:
    """Power flow: one chain of meshes from the drive to the load; supports; discs' masses."""
    geared = {w for m in meshes for w in m.wheels}
    for i, w in enumerate(wheels):
        if w.name not in geared and w.mass is None:
            faults.add(f"wheels[{i}] {w.name!r}, key 'mass'", "is required for a disc (a wheel "
                       "that no [[meshes]] entry names; a gear wheel's mass defaults to its "
                       "geometry)")  # fmt: skip
    for s in shafts:
        n = sum(b.shaft == s.name for b in bearings)
        if n < 2:
            faults.add(f"shafts {s.name!r}", f"has {n} bearing(s): each shaft needs at least two "
                       "[[bearings]] (a spring bearing carries no moment)")  # fmt: skip
    chain = gear_chain(meshes, by_wheel, drive.shaft)
    if len(chain) != len(meshes):
        done = {m.name for m in chain}
        for m in meshes:
            if m.name not in done:
                faults.add(f"meshes {m.name!r}, key 'wheels'", "the power must flow in one chain "
                           f"from the driving shaft {drive.shaft!r} to the load: each mesh's "
                           "first wheel [driving, driven] on the shaft the previous mesh "
                           "drives, one mesh per shaft (no power split)")  # fmt: skip
        return
    end = by_wheel[chain[-1].wheels[1]].shaft if chain else drive.shaft
    if load.shaft != end:
        faults.add("[load], key 'shaft'", f"= {load.shaft!r}: the load must be on the last "
                   f"shaft of the gear train, {end!r}")  # fmt: skip
