"""Shared start of the slave scripts: import the ``cosim`` bundled with the FMU.

Every FMU carries the ``cosim`` package in its resources folder, next to its
slave script (and this module). A slave calls :func:`use_bundled` before it
imports ``cosim`` and :func:`release` after: the first puts that ``cosim`` on
``sys.path`` and drops a ``cosim`` (or ``pythonfmu``) that an FMU unloaded
earlier in this process loaded from a folder that no longer exists; the
second leaves the host's ``sys.path`` as it was (child processes inherit it).
A ``cosim`` the host already imported from an existing folder is used as it is.

Start-up in any importer: numba keys its on-disk cache by the source file's
path, and importers extract an FMU to a new folder each time (fmpy, the
Compliance Checker, OMSimulator), so the kernels would be compiled again at
every launch (about 7 s). The bundled ``cosim`` is therefore imported from a
copy in the user's cache, ``$COSIM_CACHE/bundles/cosim-<id>`` (default
``~/.cache/cosim``), where ``<id>`` is the SHA-256 of the bundled sources that
the build writes to ``resources/cosim_bundle_id.txt``: one copy per content,
made once (copied to a temporary folder, compiled to bytecode, then renamed
into place), whose ``__pycache__`` keeps the bytecode and numba's machine code
for every later launch. Where the cache cannot be written, the resources' own
copy is used.
"""

import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

#: File in the resources holding the content id of the bundled cosim (written by
#: cosim.fmi.build, which names the same file).
BUNDLE_ID_FILE = "cosim_bundle_id.txt"


def bundle_folder(resources: Path) -> Path:
    """The folder to import the bundled cosim from: its cached copy, else ``resources``."""
    try:
        bundle_id = (resources / BUNDLE_ID_FILE).read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return resources
    if not re.fullmatch(r"[0-9a-f]{16,64}", bundle_id) or not (resources / "cosim").is_dir():
        return resources
    cache = os.environ.get("COSIM_CACHE") or str(Path.home() / ".cache" / "cosim")
    root = Path(cache) / "bundles"
    target = root / f"cosim-{bundle_id}"
    if (target / "cosim" / "__init__.py").is_file():
        return target
    tmp = None
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=root, prefix=".copy-"))
        shutil.copytree(resources / "cosim", tmp / "cosim")
        _compile(tmp / "cosim")
        os.rename(tmp, target)  # atomic: nobody imports a half-copied package
        tmp = None
    except OSError:
        pass  # read-only cache, or another process renamed its copy first
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return target if (target / "cosim" / "__init__.py").is_file() else resources


def _compile(package: Path) -> None:
    """Write the copy's bytecode once: under PYTHONDONTWRITEBYTECODE (common in
    containers, set on the machine of the project's measurements) Python would
    otherwise compile the bundled cosim's modules from source at every launch (about
    0.1 s of CPU). The .pyc record the sources' times, which the copy keeps."""
    import compileall

    try:
        compileall.compile_dir(str(package), quiet=2)
    except Exception:  # noqa: BLE001 - the bytecode is an optimisation only
        pass


def use_bundled(script: str) -> str:
    """Prepare the import of the cosim bundled next to ``script``.

    Returns the folder put on ``sys.path`` ("" if it was there already), for
    :func:`release`.
    """
    resources = Path(script).resolve().parent
    here = str(bundle_folder(resources))
    added = here not in sys.path
    if added:
        sys.path.insert(0, here)
    for package in ("cosim", "pythonfmu"):
        module = sys.modules.get(package)
        if module is not None and not Path(getattr(module, "__file__", None) or here).exists():
            for name in [n for n in sys.modules if n == package or n.startswith(package + ".")]:
                del sys.modules[name]
    return here if added else ""


def release(script: str, added: str) -> None:
    """Undo the ``sys.path`` change of :func:`use_bundled` once the imports are done."""
    if added and added in sys.path:
        sys.path.remove(added)
