"""``cosim build --system FILE.toml --out DIR``: the FMUs and SSP of a system file.

Writes ``DIR/<name>.ssp`` (SSP 1.0, :func:`cosim.io.ssp_pack.pack_ssp`):

* ``resources/SystemStructure.fmu``: the structure FMU carrying the file
  (``fmus/cosim_system_structure_fmu.py``; ports from the file, see
  :mod:`cosim.fmi.system_file`), with the finite-bearing tables its film
  bearings need;
* one bearing FMU instance per film bearing, named after it: ``short`` →
  ShortJournalBearing, ``finite`` → FiniteJournalBearing (its grooves as the
  parameters grooves, groove1_* ..), ``linear`` (film short) →
  LinearJournalBearing at that bearing's static load; ``ball`` and ``roller``
  → RollingElementBearing (kind, elements, geometry, cage_angle_start). Spring bearings
  stay inside the structure: K and C are constant, so an FMU would only add
  14 exchanged values per step and a coupling iteration for nothing;
* every connection (motion and shaft speed out, force, tangents and their
  evaluation point back), ``resources/structure.ssv`` (the structure's scalar
  parameters) and ``resources/bearings.ssv`` (each bearing's geometry, oil,
  shaft speed, the linear bearings' static load), and the fixed step of the
  structure's Newmark step for OMSimulator.

The bearing FMUs are the project's (:func:`cosim.fmi.build.ensure_built`).
A file with ``[[mounts]]`` builds the same way: the pedestals are structure DOFs
inside the structure FMU (outputs ``<mount>_x, _y, _vx, _vy``, listed as output
connectors in the SSD), a mounted bearing's FMU sees the journal's motion
relative to its pedestal and is the one of a bearing on rigid ground.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from cosim.errors import InputError
from cosim.fmi.build import (
    _PACKAGE_DIR,
    BOOTSTRAP,
    CAPABILITIES,
    SHIPPED_L_OVER_D,
    BuiltFMU,
    _slave_ports,
    finish_fmu,
    fmus_dir,
)
from cosim.fmi.ports import (
    BEARING_INPUTS,
    BEARING_OUTPUTS,
    FINITE_TABLE_OPTIONS,
    TABLE_FOLDER,
    UNIT_BASE,
)
from cosim.fmi.system import BEARING_INPUT_FIELDS
from cosim.fmi.system_file import (
    MOTION_FIELDS,
    SYSTEM_FMU,
    SYSTEM_PARAMETERS,
    SYSTEM_RESOURCE,
    film_bearings,
    meshed_wheels,
    parameter_values,
)

SCRIPT = "cosim_system_structure_fmu.py"
STRUCTURE = "structure"  # the structure's component name in the SSD
#: the bearing FMU of each film bearing model
BEARING_FMU_OF = {
    "short": "ShortJournalBearing",
    "finite": "FiniteJournalBearing",
    "linear": "LinearJournalBearing",
    "ball": "RollingElementBearing",
    "roller": "RollingElementBearing",
}
#: the RollingElementBearing FMU's parameters taken from the RollingBearing's fields
ROLLING_FIELDS = ("element_diameter", "pitch_diameter", "contact_angle", "clearance",
                  "contact_stiffness", "contact_damping", "roller_length", "inner_conformity",
                  "outer_conformity", "youngs_modulus", "poisson_ratio")  # fmt: skip
_SSD_NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
)
_SSV_NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)


def _check_buildable(system) -> None:
    names = [b.name for b in system.bearings]
    if STRUCTURE in names:
        raise InputError(
            f"{system.path or system.name}: [[bearings]] name = {STRUCTURE!r} is the SSP's "
            "structure component name: rename the bearing"
        )
    for b in system.bearings:
        if b.model == "linear" and b.film != "short":
            raise InputError(
                f'{system.path or system.name}: [[bearings]] {b.name!r}: model = "linear" with '
                f"film = {b.film!r} has no bearing FMU (LinearJournalBearing linearises the short "
                'film): use film = "short", or model = "finite"'
            )
    if not system.meshes:
        raise InputError(
            f"{system.path or system.name}: a system without [[meshes]] has no run yet, so "
            "no SSP (cosim model gives its modes)"
        )
    ports = {b.name: "[[bearings]]" for b in system.bearings}
    ports.update({w: "[[wheels]]" for w in meshed_wheels(system)})
    for m in system.mounts:
        if m.name in ports:
            # both would declare the structure outputs <name>_x, _y
            raise InputError(
                f"{system.path or system.name}: [[mounts]] name = {m.name!r} is also a "
                f"{ports[m.name]} name: the structure FMU's outputs {m.name}_x, {m.name}_y "
                "would clash; rename the mount"
            )


def build_structure_fmu(system_file: Path, out_dir: Path, validate: bool = True) -> BuiltFMU:
    """Build ``out_dir/SystemStructure.fmu`` carrying ``system_file`` (its resources/system.toml).

    Raises:
        SystemFileError: the file is not valid. BuildError: fmpy validation failed.
    """
    from pythonfmu.builder import FmuBuilder

    from cosim.physics.finite_bearing_table import finite_bearing_table, save_table
    from cosim.physics.system import load_system

    system = load_system(system_file)
    _check_buildable(system)
    start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        toml = tmp / SYSTEM_RESOURCE
        shutil.copyfile(system_file, toml)
        ratios = {*SHIPPED_L_OVER_D}
        ratios |= {b.length / b.diameter for b in system.bearings
                   if b.model == "finite" and not b.grooves}  # fmt: skip
        for ratio in sorted(ratios):
            save_table(finite_bearing_table(ratio), tmp / TABLE_FOLDER)
        project_files = [_PACKAGE_DIR, fmus_dir() / BOOTSTRAP, toml, tmp / TABLE_FOLDER]
        path = Path(
            FmuBuilder.build_FMU(
                fmus_dir() / SCRIPT, dest=tmp / "out", project_files=project_files, **CAPABILITIES
            )
        )
        # the ports, read from a copy of the script next to the file
        probe = tmp / "probe"
        probe.mkdir()
        for f in (fmus_dir() / SCRIPT, fmus_dir() / BOOTSTRAP, toml):
            shutil.copyfile(f, probe / f.name)
        ports = _slave_ports(probe / SCRIPT)
        target = out_dir / f"{SYSTEM_FMU}.fmu"
        shutil.move(path, target)
    return finish_fmu(SYSTEM_FMU, target, ports, validate, start)


def _real(unit: str) -> str:
    return f'<ssc:Real unit="{unit}"/>'


def _connector(name: str, kind: str, unit: str) -> str:
    return f'          <ssd:Connector name="{name}" kind="{kind}">{_real(unit)}</ssd:Connector>'


def _value(value) -> str:
    if isinstance(value, bool):
        return f'<ssv:Boolean value="{str(value).lower()}"/>'
    if isinstance(value, int):
        return f'<ssv:Integer value="{value}"/>'
    return f'<ssv:Real value="{float(value)!r}"/>'


def _ssv(name: str, description: str, values: dict) -> str:
    rows = "\n".join(
        f'    <ssv:Parameter name="{k}">{_value(v)}</ssv:Parameter>' for k, v in values.items()
    )
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet {_SSV_NS}\n'
        f'    version="1.0" name="{name}" generationTool="cosim" '
        f"description={quoteattr(description)}>\n"
        f"  <ssv:Parameters>\n{rows}\n  </ssv:Parameters>\n</ssv:ParameterSet>\n"
    )


def bearing_parameters(model) -> dict[str, dict]:
    """Per film bearing (its component name) the bearing FMU's parameter values."""
    out = {}
    system = model.system
    for b in film_bearings(system):
        spec = system.bearings[b]
        if spec.rolling is not None:  # issue 23: RollingElementBearing
            rb = spec.rolling
            values = {"kind": 0 if rb.kind == "ball" else 1, "elements": int(rb.elements)}
            values.update({name: float(getattr(rb, name)) for name in ROLLING_FIELDS})
            values["cage_angle_start"] = float(spec.cage_angle)
            values["omega"] = float(model.bearing_speed(b))
            out[spec.name] = values
            continue
        values = {
            "diameter": spec.diameter,
            "length": spec.length,
            "clearance": spec.clearance,
            "viscosity": spec.viscosity,
            "omega": float(model.bearing_speed(b)),
        }
        if spec.model == "linear":
            load = model.static.loads[b]
            values["static_load_x"], values["static_load_y"] = float(load[0]), float(load[1])
        if spec.model == "finite":
            values.update({name: start for name, _, _, _, start in FINITE_TABLE_OPTIONS})
            if spec.grooves:  # issue 23: groove1_* .. (the FMU's defaults beyond them)
                values["grooves"] = len(spec.grooves)
                for k, g in enumerate(spec.grooves, start=1):
                    values[f"groove{k}_angle"] = g.angle
                    values[f"groove{k}_width"] = g.width
                    values[f"groove{k}_pressure"] = g.pressure
                    values[f"groove{k}_length"] = g.length
        out[spec.name] = values
    return out


def system_ssd(model, stop_periods: int = 256) -> str:
    """The SystemStructure.ssd text of a :class:`~cosim.physics.system.model.SystemModel`."""
    system = model.system
    film = film_bearings(system)
    structure = []
    for b in film:
        name = system.bearings[b].name
        structure += [_connector(f"{name}_{f}", "input", u) for f, u, _ in BEARING_INPUT_FIELDS]
    units = ("m", "m", "m/s", "m/s")
    for spec in system.bearings:
        structure += [_connector(f"{spec.name}_{f}", "output", u)
                      for f, u in zip(MOTION_FIELDS, units, strict=True)]  # fmt: skip
    for b in film:
        structure.append(_connector(f"{system.bearings[b].name}_omega", "output", "rad/s"))
    for m in system.mounts:  # the pedestals' motion (issue 20), for results and plots
        structure += [_connector(f"{m.name}_{f}", "output", u)
                      for f, u in zip(MOTION_FIELDS, units, strict=True)]  # fmt: skip
    elements = [_component(STRUCTURE, SYSTEM_FMU, structure)]
    connections = []
    for b in film:
        spec = system.bearings[b]
        name, fmu = spec.name, BEARING_FMU_OF[spec.model]
        conns = [_connector(f, "input", u) for f, u, _ in BEARING_INPUTS]
        outputs = BEARING_OUTPUTS
        if spec.rolling is not None:  # no film diagnostics (eps .. p_max): its own
            outputs = (*BEARING_OUTPUTS[:10], *BEARING_OUTPUTS[-4:])
        conns += [_connector(f, "output", u) for f, u, _ in outputs]
        elements.append(_component(name, fmu, conns))
        for f in (*MOTION_FIELDS, "omega"):
            target = f
            connections.append(_connection(STRUCTURE, f"{name}_{f}", name, target))
        for f, _, _ in BEARING_INPUT_FIELDS:
            connections.append(_connection(name, f, STRUCTURE, f"{name}_{f}"))
    h = model.time_step
    stop = stop_periods * model.steps_per_mesh_period * h
    units = sorted(
        {u for _, u, _ in (*BEARING_INPUT_FIELDS, *BEARING_INPUTS, *BEARING_OUTPUTS)} | {"rad/s"}
    )
    unit_rows = "\n".join(
        f'    <ssc:Unit name="{u}"><ssc:BaseUnit '
        + " ".join(f'{k}="{v}"' for k, v in UNIT_BASE[u].items())
        + "/></ssc:Unit>"
        for u in units
    )
    oms = (
        '<oms:Annotations xmlns:oms="https://raw.githubusercontent.com/OpenModelica/'
        f'OMSimulator/master/schema/oms.xsd"><oms:SimulationInformation><oms:FixedStepMaster '
        f'description="oms-ma" stepSize="{h!r}" relativeTolerance="0.0001"/>'
        "</oms:SimulationInformation></oms:Annotations>"
    )
    desc = escape(system.description or system.name)
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {_SSD_NS}\n'
        f'    version="1.0" name="{system.name}" generationTool="cosim" '
        f'description="{desc}">\n'
        f'  <ssd:System name="{system.name}" description="SystemStructure FMU of the system '
        'file (resources/system.toml inside it) coupled to one bearing FMU per film bearing">\n'
        "    <ssd:ParameterBindings>\n"
        '      <ssd:ParameterBinding source="resources/structure.ssv"/>\n'
        '      <ssd:ParameterBinding source="resources/bearings.ssv"/>\n'
        "    </ssd:ParameterBindings>\n"
        "    <ssd:Elements>\n" + "\n".join(elements) + "\n    </ssd:Elements>\n"
        "    <ssd:Connections>\n" + "\n".join(connections) + "\n    </ssd:Connections>\n"
        '    <ssd:Annotations><ssc:Annotation type="org.openmodelica">'
        f"{oms}</ssc:Annotation></ssd:Annotations>\n"
        "  </ssd:System>\n"
        f"  <ssd:Units>\n{unit_rows}\n  </ssd:Units>\n"
        f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop!r}"/>\n'
        "</ssd:SystemStructureDescription>\n"
    )


def _component(name: str, fmu: str, connectors: list[str]) -> str:
    return (
        f'      <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary"\n'
        f'          source="resources/{fmu}.fmu" implementation="CoSimulation">\n'
        "        <ssd:Connectors>\n" + "\n".join(connectors) + "\n        </ssd:Connectors>\n"
        "      </ssd:Component>"
    )


def _connection(a: str, ac: str, b: str, bc: str) -> str:
    return (
        f'      <ssd:Connection startElement="{a}" startConnector="{ac}" endElement="{b}" '
        f'endConnector="{bc}"/>'
    )


def build_system(system_file: Path | str, out_dir: Path | str, validate: bool = True) -> Path:
    """Build ``out_dir/<name>.ssp`` of a system file (see the module docstring).

    Returns the archive's path. Raises SystemFileError / InputError for a bad
    file, BuildError when an FMU fails validation.
    """
    from cosim.fmi.build import ensure_built
    from cosim.io.ssp_pack import pack_ssp
    from cosim.physics.system import load_system
    from cosim.physics.system.model import SystemModel

    system_file, out_dir = Path(system_file), Path(out_dir)
    system = load_system(system_file)
    _check_buildable(system)
    model = SystemModel(system)
    fmus = ensure_built()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        build_structure_fmu(system_file, tmp, validate)
        for fmu in {BEARING_FMU_OF[b.model] for b in system.bearings if b.model != "spring"}:
            shutil.copyfile(fmus[fmu], tmp / f"{fmu}.fmu")
        (tmp / "SystemStructure.ssd").write_text(system_ssd(model), encoding="utf-8")
        svalues = {f"{STRUCTURE}.{k}": v for k, v in parameter_values(system).items()}
        kinds = {name: kind for name, kind, _, _ in SYSTEM_PARAMETERS}
        assert set(kinds) == {k.split(".", 1)[1] for k in svalues}
        (tmp / "structure.ssv").write_text(
            _ssv("structure", f"SystemStructure parameters of {system.name} (the file's "
                 "values; override them here)", svalues),
            encoding="utf-8",
        )  # fmt: skip
        bvalues = {f"{n}.{k}": v for n, vals in bearing_parameters(model).items()
                   for k, v in vals.items()}  # fmt: skip
        (tmp / "bearings.ssv").write_text(
            _ssv("bearings", "bearing FMU parameters, <bearing>.<variable>: geometry, oil, "
                 "shaft speed (omega), the linear bearings' static load", bvalues),
            encoding="utf-8",
        )  # fmt: skip
        out = out_dir / f"{system.name}.ssp"
        return pack_ssp(
            tmp / "SystemStructure.ssd", tmp, out, [tmp / "structure.ssv", tmp / "bearings.ssv"]
        )


__all__ = ["BEARING_FMU_OF", "bearing_parameters", "build_structure_fmu", "build_system",
           "system_ssd"]  # fmt: skip
