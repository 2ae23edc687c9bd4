"""Safe extraction of zip archives (SSP archives, FMUs) from untrusted sources.

Every entry is checked before anything is written: no absolute paths, no
``..``, no symlinks or special files, no encryption, only stored/deflated
compression, no duplicates, a bounded entry count and uncompressed size
(zip bombs). During extraction every target must resolve inside the folder
and no entry may inflate beyond its declared size.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath, PureWindowsPath

from cosim.errors import InputError

#: Default limit on the total uncompressed size of an archive (bytes).
MAX_BYTES = 1 << 30
#: Default limit on the number of entries of an archive.
MAX_ENTRIES = 10_000


def is_windows_absolute(name: str) -> bool:
    """A name Windows would read as absolute (a drive such as ``C:``, or a root): refused
    as an entry name or a source on every platform."""
    win = PureWindowsPath(name)
    return bool(win.drive or win.root)


def check_entries(
    archive: Path, zf: zipfile.ZipFile, max_bytes: int, max_entries: int, kind: str = "SSP archive"
) -> None:
    """Refuse an archive with a dangerous or oversized entry (before extracting)."""
    infos = zf.infolist()
    if len(infos) > max_entries:
        raise InputError(
            f"{archive}: {len(infos)} entries exceed the limit of {max_entries} "
            f"(entry {infos[max_entries].filename!r} is the first one over it)"
        )
    total = 0
    seen: set[str] = set()
    for info in infos:
        name = info.filename
        where = f"{archive}: entry {name!r}"
        if "\x00" in name or "\\" in name:
            raise InputError(f"{where}: a NUL or backslash in an entry name is not allowed")
        if name.startswith("/") or is_windows_absolute(name):
            raise InputError(f"{where}: absolute paths are not allowed in an {kind}")
        parts = PurePosixPath(name).parts
        if ".." in parts:
            raise InputError(f"{where}: '..' in an entry path is not allowed (zip slip)")
        mode = info.external_attr >> 16
        if info.create_system == 3 and stat.S_IFMT(mode):
            if stat.S_ISLNK(mode):
                raise InputError(f"{where}: symbolic links are not allowed in an {kind}")
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise InputError(f"{where}: only regular files and folders are allowed")
        if info.flag_bits & 0x1:
            raise InputError(f"{where}: encrypted entries are not allowed (SSP 1.0 §3)")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise InputError(
                f"{where}: compression method {info.compress_type} is not allowed "
                "(SSP 1.0: 0 = stored or 8 = deflated)"
            )
        key = name.rstrip("/")
        if key in seen:
            raise InputError(f"{where}: duplicate entry")
        seen.add(key)
        total += info.file_size
        if total > max_bytes:
            raise InputError(
                f"{where}: the archive's uncompressed size passes the limit of {max_bytes} "
                f"bytes here ({info.file_size} bytes declared for this entry, {total} in "
                "total): refused as a possible zip bomb"
            )


def safe_extract(
    archive: Path,
    dest: Path,
    max_bytes: int = MAX_BYTES,
    max_entries: int = MAX_ENTRIES,
    kind: str = "SSP archive",
) -> None:
    """Extract ``archive`` (a ``kind``, for messages) into ``dest`` after :func:`check_entries`.

    Every target must resolve inside ``dest`` (this also defeats symlinks
    already present in ``dest``); an entry that inflates beyond its declared
    size, or beyond ``max_bytes`` in total, stops the extraction.
    """
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as err:
        raise InputError(f"{archive}: not a readable zip archive ({kind}): {err}") from None
    with zf:
        check_entries(archive, zf, max_bytes, max_entries, kind)
        root = dest.resolve()
        root.mkdir(parents=True, exist_ok=True)
        written = 0
        for info in zf.infolist():
            where = f"{archive}: entry {info.filename!r}"
            target = (root / info.filename).resolve()
            if target != root and root not in target.parents:
                raise InputError(f"{where}: resolves outside the extraction folder {root}")
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            left = info.file_size
            try:
                with zf.open(info) as src, open(target, "wb") as dst:
                    while chunk := src.read(1 << 20):
                        left -= len(chunk)
                        written += len(chunk)
                        if left < 0 or written > max_bytes:
                            raise InputError(
                                f"{where}: inflates beyond its declared size of "
                                f"{info.file_size} bytes: refused as a possible zip bomb"
                            )
                        dst.write(chunk)
            except (zipfile.BadZipFile, OSError, EOFError) as err:
                raise InputError(f"{where}: cannot be extracted: {err}") from None
