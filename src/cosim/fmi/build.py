"""Build the project's FMUs: pythonfmu + a corrected modelDescription.xml.

``python -m cosim.fmi.build [--out DIR]`` (or ``cosim build``) builds

    DIR/ShortJournalBearing.fmu   (fmus/cosim_bearing_fmu.py)
    DIR/LinearJournalBearing.fmu  (fmus/cosim_linear_bearing_fmu.py)
    DIR/FiniteJournalBearing.fmu  (fmus/cosim_finite_bearing_fmu.py)
    DIR/RollingElementBearing.fmu (fmus/cosim_rolling_bearing_fmu.py)
    DIR/GearShaftStructure.fmu    (fmus/cosim_structure_fmu.py)

with DIR = build/fmus by default. Each FMU bundles the ``cosim`` package
source in its resources, so a Python with numpy and scipy runs it without
this project installed. FiniteJournalBearing and GearShaftStructure (whose
``film_model`` may be the finite bearing) also ship the finite-bearing tables
of :data:`SHIPPED_L_OVER_D` in ``resources/finite_bearing``: building a table
imports scipy.interpolate (see :data:`FMU_FORBIDDEN_MODULES`), so the FMUs
must not build the paper's tables themselves. They are taken from
:func:`cosim.physics.finite_bearing_table.finite_bearing_table` (the user's
cache; built there first if missing: seconds per table), the same files the
monolithic engine reads.

pythonfmu 0.7 lists the outputs in ModelStructure without dependencies (an
importer must then assume every output depends on every input) and writes no
InitialUnknowns and no units. After building, the modelDescription.xml inside
the zip is rewritten from what the slave declared through
:class:`cosim.fmi.ports.Ports`: UnitDefinitions, ``Outputs`` with their true
``dependencies``/``dependenciesKind`` and the ``InitialUnknowns`` FMI 2.0
requires. The linux64 wrapper binary is patched against pythonfmu 0.7's
use-after-free at exit (:mod:`cosim.fmi.wrapper_patch`). Every FMU is then
checked with :func:`fmpy.validation.validate_fmu`.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
import time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from defusedxml.ElementTree import fromstring

from cosim.errors import CosimError
from cosim.fmi.ports import TABLE_FOLDER, UNIT_BASE, Ports
from cosim.fmi.wrapper_patch import patch_wrapper

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # src/cosim
_REPO_ROOT = Path(__file__).resolve().parents[3]

#: FMU name → slave script (in the repository's fmus/ folder).
FMU_SCRIPTS = {
    "ShortJournalBearing": "cosim_bearing_fmu.py",
    "LinearJournalBearing": "cosim_linear_bearing_fmu.py",
    "FiniteJournalBearing": "cosim_finite_bearing_fmu.py",
    "RollingElementBearing": "cosim_rolling_bearing_fmu.py",
    "GearShaftStructure": "cosim_structure_fmu.py",
}

#: FMUs that ship prebuilt finite-bearing tables (resources/finite_bearing).
FMUS_WITH_TABLES = ("FiniteJournalBearing", "GearShaftStructure")
#: L/D of the shipped tables (default table options): the paper's bearings (14/70,
#: 18/90) and the L/D = 0.5 variant of cosim.physics.structure.l_over_d_variant.
SHIPPED_L_OVER_D = (0.2, 0.5)

#: Modules a slave must not import (tested on every slave script). scipy's
#: ``_uarray`` (loaded by scipy.optimize, scipy.interpolate, scipy.fft) frees its
#: module state twice at Py_Finalize (scipy issue 21214 and its kin): harmless at
#: the exit of a Python process, but pythonfmu finalises its interpreter while the
#: host lives on, and C hosts (the FMU Compliance Checker) then crash at exit in 1
#: run of 4 to 3 of 3, with or without the wrapper patch.
FMU_FORBIDDEN_MODULES = ("scipy._lib._uarray",)

#: FMI capability flags set on every FMU (pythonfmu build options).
CAPABILITIES = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

DEFAULT_OUT = Path("build") / "fmus"

#: Module every slave imports first (fmus/), bundled into each FMU's resources.
BOOTSTRAP = "cosim_fmu_bootstrap.py"
#: Resources file with the content id of the bundled cosim: the bootstrap imports
#: the package from a copy keyed by it (numba's cache keys on source paths).
BUNDLE_ID_FILE = "cosim_bundle_id.txt"


class BuildError(CosimError):
    """An FMU could not be built or failed validation."""


@dataclass(frozen=True)
class BuiltFMU:
    """One built FMU: its path, fmpy validation problems (empty = valid), build time (s),
    and what :func:`cosim.fmi.wrapper_patch.patch_wrapper` did to its linux64 binary."""

    name: str
    path: Path
    problems: tuple[str, ...]
    seconds: float
    wrapper: str = ""


def fmus_dir() -> Path:
    """The folder of the slave scripts (``<repo>/fmus``)."""
    path = _REPO_ROOT / "fmus"
    if not path.is_dir():
        raise BuildError(
            f"slave scripts not found: {path} does not exist. Build the FMUs from a source "
            "checkout of the project (the scripts are not part of the installed package)"
        )
    return path


def _slave_ports(script: Path) -> Ports:
    """Instantiate the slave class of ``script`` to read its ports: the class
    pythonfmu's builder picks (the deepest Fmi2Slave subclass; a slave script may
    derive from the shared classes of :mod:`cosim.fmi.bearing_slave`)."""
    from pythonfmu.builder import get_model_class

    if str(script.parent) not in sys.path:
        sys.path.insert(0, str(script.parent))
    try:
        slave_class = get_model_class(script)
    except ValueError as err:  # none, or several equally deep
        raise BuildError(f"{script}: {err}") from None
    slave = slave_class(instance_name="modelDescription", resources=str(script.parent))
    ports = getattr(slave, "ports", None)
    if not isinstance(ports, Ports):
        raise BuildError(f"{script}: the slave declares no cosim.fmi.ports.Ports as .ports")
    return ports


def _unit_definitions(units: Sequence[str]) -> ET.Element:
    node = ET.Element("UnitDefinitions")
    for unit in units:
        if unit not in UNIT_BASE:
            raise BuildError(f"unit {unit!r} has no SI definition in cosim.fmi.ports.UNIT_BASE")
        u = ET.SubElement(node, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in UNIT_BASE[unit].items()})
    return node


def rewrite_model_description(xml: bytes, ports: Ports) -> bytes:
    """A modelDescription.xml with UnitDefinitions and the true ModelStructure.

    Args:
        xml: the modelDescription.xml pythonfmu wrote.
        ports: the port declarations of the slave (dependencies per output).

    Outputs list the inputs they depend on in step mode (empty = no direct
    feedthrough); InitialUnknowns are all outputs (initial = calculated), each
    depending on the parameters and, for the bearings, on the inputs.
    """
    root = fromstring(xml)
    variables = root.find("ModelVariables")
    index = {sv.get("name"): i for i, sv in enumerate(variables, start=1)}
    units = sorted({r.get("unit") for r in variables.iter("Real") if r.get("unit")})
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, _unit_definitions(units))

    structure = root.find("ModelStructure")
    root.remove(structure)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = sorted(ports.outputs.items(), key=lambda item: index[item[0]])
    params = [index[p] for p in ports.parameters]
    inputs = [index[i] for i in ports.inputs]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for name, dep in outputs:
            deps = sorted(index[d] for d in dep.inputs)
            attrib = {"index": str(index[name]), "dependencies": " ".join(map(str, deps))}
            if deps:
                attrib["dependenciesKind"] = " ".join([dep.kind] * len(deps))
            ET.SubElement(node, "Unknown", attrib)
        node = ET.SubElement(structure, "InitialUnknowns")
        knowns = sorted(params + (inputs if ports.initial_depends_on_inputs else []))
        for name, _ in outputs:
            ET.SubElement(
                node,
                "Unknown",
                {"index": str(index[name]), "dependencies": " ".join(map(str, knowns))},
            )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _rewrite_zip(fmu: Path, members: dict[str, bytes]) -> None:
    """Replace members of the zip ``fmu`` (atomic: a temporary file is renamed)."""
    fd, tmp = tempfile.mkstemp(suffix=".fmu", dir=fmu.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in src.infolist():
                if info.filename not in members:
                    dst.writestr(info.filename, src.read(info))
            for name, data in members.items():
                dst.writestr(name, data)
        os.replace(tmp, fmu)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def bundle_id(zf: zipfile.ZipFile) -> str:
    """SHA-256 (hex, 32 digits) of the ``resources/cosim/`` members of an FMU (names and bytes)."""
    digest = hashlib.sha256()
    for member in sorted(n for n in zf.namelist() if n.startswith("resources/cosim/")):
        digest.update(member.encode() + b"\0" + zf.read(member) + b"\0")
    return digest.hexdigest()[:32]


def shipped_tables(folder: Path) -> Path:
    """Write the tables of :data:`SHIPPED_L_OVER_D` into ``folder/finite_bearing``.

    They come from the user's cache (built there first when missing). Returns
    the folder, to be bundled as ``resources/finite_bearing``.
    """
    from cosim.physics.finite_bearing_table import finite_bearing_table, save_table

    target = folder / TABLE_FOLDER
    for l_over_d in SHIPPED_L_OVER_D:
        save_table(finite_bearing_table(l_over_d), target)
    return target


def build_fmu(name: str, out_dir: Path, validate: bool = True) -> BuiltFMU:
    """Build one FMU (``name`` a key of :data:`FMU_SCRIPTS`) into ``out_dir``.

    Raises:
        BuildError: unknown name, missing scripts, or (with validate) fmpy
            validation problems.
    """
    from pythonfmu.builder import FmuBuilder

    if name not in FMU_SCRIPTS:
        raise BuildError(f"unknown FMU {name!r}: choose one of {', '.join(FMU_SCRIPTS)}")
    start = time.perf_counter()
    script = fmus_dir() / FMU_SCRIPTS[name]
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        project_files = [_PACKAGE_DIR, fmus_dir() / BOOTSTRAP]
        if name in FMUS_WITH_TABLES:
            project_files.append(shipped_tables(Path(tmp)))
        path = Path(
            FmuBuilder.build_FMU(script, dest=out_dir, project_files=project_files, **CAPABILITIES)
        )
    if path.name != f"{name}.fmu":  # pragma: no cover - model name = class name
        raise BuildError(f"{script} built {path.name}, expected {name}.fmu")
    return finish_fmu(name, path, _slave_ports(script), validate, start)


def finish_fmu(name: str, path: Path, ports, validate: bool, start: float) -> BuiltFMU:
    """Fix up a freshly built ``path`` (= ``<name>.fmu``) in place and check it.

    Rewrites its modelDescription.xml with ``ports`` (:func:`rewrite_model_description`),
    adds the bundle id, patches the linux64 wrapper (:func:`patch_wrapper`) and, with
    ``validate``, runs fmpy's validation (:class:`BuildError` on any problem).
    ``start`` is the :func:`time.perf_counter` reading when the build began (seconds).
    """
    binary = f"binaries/linux64/{name}.so"
    with zipfile.ZipFile(path) as zf:
        xml = zf.read("modelDescription.xml")
        members = {"modelDescription.xml": rewrite_model_description(xml, ports)}
        members[f"resources/{BUNDLE_ID_FILE}"] = (bundle_id(zf) + "\n").encode()
        wrapper = "no linux64 binary"
        if binary in zf.namelist():
            patched = patch_wrapper(zf.read(binary))
            members[binary] = patched.data
            wrapper = f"{patched.status}: {patched.detail}"
    _rewrite_zip(path, members)
    problems: tuple[str, ...] = ()
    if validate:
        from fmpy.validation import validate_fmu

        problems = tuple(validate_fmu(str(path)))
        if problems:
            raise BuildError(f"{path} fails fmpy validation: " + "; ".join(problems))
    return BuiltFMU(name, path, problems, time.perf_counter() - start, wrapper)


def build_all(out_dir: Path | str = DEFAULT_OUT, validate: bool = True) -> list[BuiltFMU]:
    """Build every FMU of :data:`FMU_SCRIPTS` into ``out_dir`` (default build/fmus)."""
    return [build_fmu(name, Path(out_dir), validate) for name in FMU_SCRIPTS]


def _sources() -> list[Path]:
    return sorted([*(_PACKAGE_DIR.rglob("*.py")), *(fmus_dir().glob("*.py"))])


def _newest_source() -> float:
    return max(p.stat().st_mtime for p in _sources())


def source_digest() -> str:
    """A digest of the project's sources (the ``cosim`` package and the FMU scripts):
    the key of what a shared cache built from them (``$COSIM_CACHE``), so that two
    checkouts or versions never take each other's FMUs for their own (a file's mtime
    says nothing about which checkout built it)."""
    digest = hashlib.sha256()
    for path in _sources():  # (sorted: the same order in every checkout)
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def ensure_built(out_dir: Path | str | None = None) -> dict[str, Path]:
    """Paths of the built FMUs, (re)building those missing or older than the sources.

    Args:
        out_dir: default ``<repo>/build/fmus``.
    """
    out = Path(out_dir) if out_dir is not None else _REPO_ROOT / DEFAULT_OUT
    newest = _newest_source()
    paths = {}
    for name in FMU_SCRIPTS:
        path = out / f"{name}.fmu"
        if not path.exists() or path.stat().st_mtime < newest:
            path = build_fmu(name, out).path
        paths[name] = path
    return paths


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``cosim build`` / ``python -m cosim.fmi.build``."""
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--no-validate", action="store_true", help="skip the fmpy validation of the FMUs"
    )


def run(args: argparse.Namespace) -> int:
    """Build all FMUs and print one line per FMU; returns the exit status."""
    for built in build_all(args.out, validate=not args.no_validate):
        check = "not validated" if args.no_validate else "fmpy validate: ok"
        print(f"{built.path}  ({built.seconds:.1f} s, {check})")
        print(f"  linux64 wrapper {built.wrapper}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim.fmi.build``: build the FMUs; user errors exit 2 without traceback."""
    parser = argparse.ArgumentParser(
        prog="python -m cosim.fmi.build", description="Build the FMUs into build/fmus."
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except CosimError as err:
        print(f"cosim build: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
