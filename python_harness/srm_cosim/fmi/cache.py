"""FMUs extracted once per content and shared between processes: the extraction cache.

An FMU is extracted to `<cache>/fmu/<sha256 of the .fmu file>-<platform>/`, with only what runs
here: modelDescription.xml, the binaries of one platform (this one by default) and resources/,
not the other platforms' binaries, the documentation or the sources. The folder is
`locations.cache_dir()` ($SRM_COSIM_CACHE, else the platform's cache folder; SRM_COSIM_CACHE=off
extracts to a temporary folder per process instead, as before).

- The key is the file's content, hashed in full (SHA-256, ~3 ms for both FMUs): a size and a
  modification time say nothing of the content (an FMU rebuilt within a clock tick, or copied
  with its times kept, would get another's binaries).
- An entry is written atomically: extracted to a temporary folder in the cache, its manifest
  (each file's size) written last, then renamed into place; of two processes extracting the same
  FMU at once, the loser of the rename discards its copy and uses the winner's.
- An entry is checked at every use (its manifest, and each file there with its size); one that
  is damaged is moved aside and extracted again.
- The cache is bounded (SRM_COSIM_CACHE_MB, 256 MB by default): after an extraction the least
  recently used entries beyond the bound are removed, except those used in the last GRACE_S
  seconds (another process may be loading them)."""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import json
import os
import shutil
import tempfile
import time
import uuid
from collections.abc import Callable, Collection
from pathlib import Path

from fmpy import extract
from fmpy import platform as HOST_PLATFORM

from srm_cosim.fmi.archive import check_archive
from srm_cosim.locations import cache_dir, cache_limit_bytes

MANIFEST = ".srm-cosim-entry.json"
GRACE_S = 600.0  # an entry used this recently is not evicted, nor a temporary folder this young removed
_HASHED: dict[tuple[str, int, int, int, int], str] = {}  # per process: a file version's content hash


def content_hash(path: Path) -> str:
    """The SHA-256 of the file's bytes, hashed once per process and file version."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns, stat.st_ino, stat.st_ctime_ns)
    digest = _HASHED.get(key)
    if digest is None:
        sha = hashlib.sha256()
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                sha.update(block)
        digest = _HASHED[key] = sha.hexdigest()
    return digest


def members_for(platform: str) -> Callable[[str], bool]:
    """The members of an FMU that run on `platform`: the model description, the platform's
    binaries and the resources."""
    prefixes = (f"binaries/{platform}/", "resources/")
    return lambda name: name == "modelDescription.xml" or name.startswith(prefixes)


def _files_of(folder: Path) -> dict[str, int]:
    return {
        p.relative_to(folder).as_posix(): p.stat().st_size
        for p in folder.rglob("*")
        if p.is_file() and p.name != MANIFEST
    }


def _valid(entry: Path, digest: str, required: str = "modelDescription.xml") -> bool:
    """Whether an entry is whole: its manifest names this content, it holds `required`, and each
    file is there with its size."""
    try:
        manifest = json.loads((entry / MANIFEST).read_text())
        files = manifest["files"]
        return (
            manifest.get("sha256") == digest
            and required in files
            and all((entry / name).stat().st_size == size for name, size in files.items())
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False


def _discard(folder: Path) -> None:
    """Removes a folder, first moving it aside (atomic), so no process finds it half removed."""
    trash = folder.with_name(f".trash-{uuid.uuid4().hex}")
    try:
        folder.rename(trash)
    except OSError:
        return  # gone already (another process moved it), or not ours to move
    shutil.rmtree(trash, ignore_errors=True)


def _extract_into(
    fmu: Path, root: Path, entry: Path, digest: str, platform: str, include: Callable[[str], bool] | None = None
) -> None:
    """Extracts (what runs on `platform`, or what `include` takes) to a temporary folder in the
    cache, then renames it into place; a process that lost the race discards its copy. The archive
    is checked first (fmi/archive.py: no entry outside the folder, no link, no bomb)."""
    check_archive(fmu, "SSP" if platform == "ssp" else "FMU")
    temporary = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
    try:
        extract(fmu, temporary, include=include or members_for(platform))
        manifest = {"sha256": digest, "platform": platform, "source": str(fmu), "files": _files_of(temporary)}
        (temporary / MANIFEST).write_text(json.dumps(manifest, indent=1))
        try:
            temporary.rename(entry)
        except OSError:  # another process's entry is there (ENOTEMPTY, EEXIST)
            shutil.rmtree(temporary, ignore_errors=True)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


def _used(entry: Path) -> float:
    try:
        return (entry / MANIFEST).stat().st_mtime
    except OSError:
        return entry.stat().st_mtime


def _size(entry: Path) -> int:
    try:
        return sum(json.loads((entry / MANIFEST).read_text())["files"].values())
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return sum(_files_of(entry).values())


def evict(root: Path, limit: int, keep: Path | None = None) -> list[Path]:
    """Removes the least recently used entries until the cache holds at most `limit` bytes (the
    entry `keep`, and any used in the last GRACE_S seconds, stay), and temporary folders older
    than GRACE_S left by a process that died; returns the entries removed."""
    now = time.time()
    entries = []
    for folder in root.iterdir():
        try:
            if folder.name.startswith((".tmp-", ".trash-")):
                if now - folder.stat().st_mtime > GRACE_S:
                    shutil.rmtree(folder, ignore_errors=True)
            elif folder.is_dir():
                entries.append((_used(folder), _size(folder), folder))
        except OSError:
            continue  # removed by another process meanwhile
    total = sum(size for _, size, _ in entries)
    removed = []
    for used, size, folder in sorted(entries, key=lambda e: e[0]):
        if total <= limit:
            break
        if folder == keep or now - used < GRACE_S:
            continue
        _discard(folder)
        total -= size
        removed.append(folder)
    return removed


def cached_extraction(fmu: Path, platform: str = HOST_PLATFORM) -> Path | None:
    """The cache's entry for `fmu` on `platform`, extracted now if it is not there or damaged;
    None when the cache is off (SRM_COSIM_CACHE=off)."""
    return _entry_for(fmu, platform, members_for(platform), "modelDescription.xml")


def cached_members(archive: Path, members: Collection[str], tag: str) -> Path | None:
    """The cache's entry holding `members` of a zip archive (an SSP's FMUs: tag "ssp"), keyed by
    the archive's content and bounded with the FMU entries; None when the cache is off."""
    wanted = frozenset(members)
    if not wanted:
        raise ValueError("cached_members: no member to extract")
    return _entry_for(archive, tag, wanted.__contains__, min(wanted))


def _entry_for(archive: Path, tag: str, include: Callable[[str], bool], required: str) -> Path | None:
    top = cache_dir()
    if top is None:
        return None
    root = top / "fmu"
    root.mkdir(parents=True, exist_ok=True)
    digest = content_hash(archive)
    entry = root / f"{digest}-{tag}"
    for _ in range(3):  # a damaged entry is moved aside and extracted again; a race lost is retried
        if _valid(entry, digest, required):
            with contextlib.suppress(OSError):  # a cache shared read-only is still used
                os.utime(entry / MANIFEST)  # recently used, for the eviction
            return entry
        if entry.exists():
            _discard(entry)
        _extract_into(archive, root, entry, digest, tag, include)
        if _valid(entry, digest, required):
            evict(root, cache_limit_bytes(), keep=entry)
            return entry
    raise OSError(f"the cache entry {entry} keeps coming out damaged")


def temporary_extraction(
    fmu: Path, platform: str = HOST_PLATFORM, include: Callable[[str], bool] | None = None, kind: str = "FMU"
) -> Path:
    """A process's own extraction (the cache off, or not writable): what runs on `platform` (or
    what `include` takes), in a temporary folder removed when the process exits; the archive is
    checked first (fmi/archive.py)."""
    check_archive(fmu, kind)
    folder = Path(tempfile.mkdtemp(prefix="srm-cosim-fmu-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return Path(extract(fmu, folder, include=include or members_for(platform)))
