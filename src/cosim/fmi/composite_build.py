"""Build the composite FMU ``GearTransmission``: a whole SSP system as one FMU.

``cosim build --composite SYSTEM.ssp --out DIR`` writes ``DIR/GearTransmission.fmu``
(``--composite FILE.toml`` or ``--composite --system FILE.toml``: a system file's
SSP, built first into a temporary folder)
(slave script ``fmus/cosim_composite_fmu.py``): pythonfmu with the ``cosim``
package, the bootstrap and the SSP archive (as ``resources/system.ssp``, its
FMUs and .ssv values inside) in the resources; then, as for the project's
other FMUs (:mod:`cosim.fmi.build`), the modelDescription.xml rewritten from
the slave's ports (units, output dependencies, InitialUnknowns), the content
id of the bundled cosim written, the linux64 wrapper patched and the FMU
checked with fmpy's validation. The outputs are named after the SSP's
bearing components, so the system is read (and checked as ``cosim run``
checks it) at build time.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from cosim.errors import InputError
from cosim.fmi.build import (
    _PACKAGE_DIR,
    BOOTSTRAP,
    CAPABILITIES,
    BuildError,
    BuiltFMU,
    finish_fmu,
    fmus_dir,
)

COMPOSITE_NAME = "GearTransmission"
COMPOSITE_SCRIPT = "cosim_composite_fmu.py"
#: the SSP's name in the resources (cosim.composite.SYSTEM_FILE)
SYSTEM_FILE = "system.ssp"


def _ports(script: Path, resources: Path):
    """The slave's ports, from an instance whose resources hold the system."""
    from pythonfmu.builder import get_model_class

    sys.path.insert(0, str(script.parent))
    try:
        slave_class = get_model_class(script)
    finally:
        sys.path.remove(str(script.parent))
    return slave_class(instance_name="modelDescription", resources=str(resources)).ports


def build_composite(system: Path | str, out_dir: Path | str, validate: bool = True) -> BuiltFMU:
    """Build ``out_dir/GearTransmission.fmu`` from the SSP archive ``system``, or from a
    system file ``FILE.toml``: its SSP is built first (``cosim build --system``, into a
    temporary folder) and that archive goes into the composite.

    Raises:
        InputError: the system is not an .ssp archive or a .toml system file, or not
            one ``cosim run`` accepts (the message of :func:`cosim.io.ssp.load_system`,
            :func:`cosim.cosimulation.identify_roles` or the system file's parser).
        BuildError: pythonfmu failed, or fmpy validation found problems.
    """
    system = Path(system)
    if not system.is_file():
        raise InputError(
            f"{system}: no such file (cosim build --composite needs an .ssp archive or a "
            "system file FILE.toml)"
        )
    suffix = system.suffix.lower()
    if suffix not in (".ssp", ".toml"):
        raise InputError(
            f"{system}: cosim build --composite needs an .ssp archive (the system's FMUs and "
            "parameter values inside it) or a system file FILE.toml; pack a bare .ssd first"
        )
    if suffix == ".ssp":
        return _build_from_ssp(system, Path(out_dir), validate)
    from cosim.fmi.system_build import build_system

    with tempfile.TemporaryDirectory() as tmp:
        ssp = build_system(system, Path(tmp), validate)
        return _build_from_ssp(Path(ssp), Path(out_dir), validate)


def _build_from_ssp(system: Path, out_dir: Path, validate: bool) -> BuiltFMU:
    from pythonfmu.builder import FmuBuilder

    from cosim.composite import open_system, system_interface

    system_interface(open_system(system))  # checked as cosim run checks it
    start = time.perf_counter()
    script = fmus_dir() / COMPOSITE_SCRIPT
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        ssp = Path(tmp) / SYSTEM_FILE
        shutil.copyfile(system, ssp)
        project_files = [_PACKAGE_DIR, fmus_dir() / BOOTSTRAP, ssp]
        path = Path(
            FmuBuilder.build_FMU(script, dest=out_dir, project_files=project_files, **CAPABILITIES)
        )
        resources = Path(tmp) / "resources"
        resources.mkdir()
        shutil.copyfile(ssp, resources / SYSTEM_FILE)
        ports = _ports(script, resources)
    if path.name != f"{COMPOSITE_NAME}.fmu":  # pragma: no cover - model name = class name
        raise BuildError(f"{script} built {path.name}, expected {COMPOSITE_NAME}.fmu")
    return finish_fmu(COMPOSITE_NAME, path, ports, validate, start)


def ensure_composite(system: Path | str, out_dir: Path | str) -> Path:
    """``out_dir/GearTransmission.fmu`` of ``system``, (re)built when missing or older
    than the system archive or the project's sources (as :func:`cosim.fmi.build.ensure_built`)."""
    from cosim.fmi.build import _newest_source

    path = Path(out_dir) / f"{COMPOSITE_NAME}.fmu"
    newest = max(_newest_source(), Path(system).stat().st_mtime)
    if not path.exists() or path.stat().st_mtime < newest:
        path = build_composite(system, out_dir).path
    return path
