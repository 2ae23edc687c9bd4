"""Shared start of the slave scripts: import the ``cosim`` bundled with the FMU.

Every FMU carries the ``cosim`` package in its resources folder, next to its
slave script (and this module). A slave calls :func:`use_bundled` before it
imports ``cosim`` and :func:`release` after: the first puts the resources
folder on ``sys.path`` and drops a ``cosim`` (or ``pythonfmu``) that an FMU
unloaded earlier in this process loaded from a folder that no longer exists;
the second leaves the host's ``sys.path`` as it was (child processes inherit
it). A ``cosim`` the host already imported from an existing folder is used as
it is.
"""

import sys
from pathlib import Path


def use_bundled(script: str) -> bool:
    """Prepare the import of the cosim next to ``script``; True if the path was added."""
    here = str(Path(script).resolve().parent)
    added = here not in sys.path
    if added:
        sys.path.insert(0, here)
    for package in ("cosim", "pythonfmu"):
        module = sys.modules.get(package)
        if module is not None and not Path(getattr(module, "__file__", None) or here).exists():
            for name in [n for n in sys.modules if n == package or n.startswith(package + ".")]:
                del sys.modules[name]
    return added


def release(script: str, added: bool) -> None:
    """Undo the ``sys.path`` change of :func:`use_bundled` once the imports are done."""
    here = str(Path(script).resolve().parent)
    if added and here in sys.path:
        sys.path.remove(here)
