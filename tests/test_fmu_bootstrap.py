"""The FMUs' bootstrap (fmus/cosim_fmu_bootstrap.py): the bundled cosim's cached copy."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

from cosim.fmi.build import fmus_dir


def test_the_bundle_copy_carries_bytecode_that_a_host_without_bytecode_writing_uses(
    tmp_path, monkeypatch
):
    """The copy in $COSIM_CACHE/bundles is compiled once when made: a later launch
    under PYTHONDONTWRITEBYTECODE imports every module from its .pyc (Python's own
    audit event 'compile' never fires for them) instead of compiling the sources."""
    resources = tmp_path / "resources"
    package = resources / "cosim"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("from cosim.sub import mod\n")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "mod.py").write_text("VALUE = 42\n")
    (resources / "cosim_bundle_id.txt").write_text("0123456789abcdef0123\n")
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    sys.path.insert(0, str(fmus_dir()))
    try:
        from cosim_fmu_bootstrap import bundle_folder
    finally:
        sys.path.remove(str(fmus_dir()))
    folder = bundle_folder(resources)
    assert folder == tmp_path / "cache" / "bundles" / "cosim-0123456789abcdef0123"
    for source in folder.rglob("*.py"):
        assert Path(importlib.util.cache_from_source(source)).is_file(), source
    code = textwrap.dedent(f"""
        import sys
        compiled = []
        sys.addaudithook(lambda e, a: compiled.append(str(a[1])) if e == "compile" else None)
        sys.path.insert(0, {str(folder)!r})
        import cosim
        assert cosim.mod.VALUE == 42 and cosim.__file__.startswith({str(folder)!r})
        print([c for c in compiled if c.startswith({str(folder)!r})])
    """)
    env = {"PYTHONDONTWRITEBYTECODE": "1", "PATH": "/usr/bin:/bin"}
    done = subprocess.run(  # -S: no site-packages, so no installed cosim either
        [sys.executable, "-S", "-c", code], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[]"


def test_the_shared_cache_key_follows_the_sources_content_not_their_age(tmp_path, monkeypatch):
    """Two checkouts share $COSIM_CACHE: a system SSP built by one must not pass for
    the other's because its file is newer (seen: a clone took a newer checkout's
    SystemStructure.fmu, whose script called a method its own cosim did not have).
    The key is a digest of the sources' content: a changed source changes it even
    when its mtime is older, and the same content gives the same key."""
    import os

    from cosim.fmi import build
    from cosim.system_cosim import system_ssp_path

    source = tmp_path / "module.py"
    source.write_text("A = 1\n")
    monkeypatch.setattr(build, "_sources", lambda: [source])
    first = build.source_digest()
    source.write_text("A = 2\n")
    os.utime(source, (0, 0))  # older than anything built
    second = build.source_digest()
    source.write_text("A = 1\n")
    assert first != second and build.source_digest() == first

    built = []
    monkeypatch.setattr(
        "cosim.fmi.system_build.build_system", lambda f, folder: built.append(folder)
    )
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    example = (
        Path(__file__).resolve().parents[1] / "examples/double_reduction/double_reduction.toml"
    )
    a = system_ssp_path(example)
    source.write_text("A = 2\n")
    b = system_ssp_path(example)
    assert a.parent != b.parent and built == [a.parent, b.parent]
