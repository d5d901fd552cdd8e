"""What an archive (an .fmu, an .ssp) or an XML file from someone else must be before we unpack or
parse it: checked from the zip's central directory before a byte is extracted, and with a parser
that expands no entity, loads no DTD and touches no network (docs/robustness.md, the threat model).

The limits are far above our own FMUs (the plant unpacks to 5.3 MB, its largest entry is 2.3 MB,
its most compressed entry 17:1) and are set by environment variables read at each check:

    SRM_COSIM_MAX_UNZIPPED_MB   all entries together, uncompressed        (default 1024 MB)
    SRM_COSIM_MAX_ENTRY_MB      one entry, uncompressed                    (default 512 MB)
    SRM_COSIM_MAX_ZIP_RATIO     uncompressed : compressed of one entry     (default 100)
                                above RATIO_FROM_BYTES (smaller entries may compress as they like)
    SRM_COSIM_MAX_ZIP_ENTRIES   entries of one archive                     (default 100000)
"""

from __future__ import annotations

import io
import os
import posixpath
import re
import stat
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from srm_cosim.errors import UserError

MAX_UNZIPPED_MB = 1024.0  # all of an archive: 200 times our plant FMU, still a few seconds to unpack
MAX_ENTRY_MB = 512.0  # one entry: a binary or a table of a big model fits, a bomb's single entry does not
MAX_ZIP_RATIO = 100.0  # deflate tops out near 1030:1 on zeros; text and binaries compress 2-20:1
MAX_ZIP_ENTRIES = 100000.0  # our FMUs hold 41 and 56; a million empty files would fill a disk's inodes
RATIO_FROM_BYTES = 1 << 20  # the ratio is judged on entries of at least 1 MiB
MAX_XML_DEPTH = 64  # element nesting; an FMI or SSP file needs about 10 levels
LIMITS = {
    "SRM_COSIM_MAX_UNZIPPED_MB": MAX_UNZIPPED_MB,
    "SRM_COSIM_MAX_ENTRY_MB": MAX_ENTRY_MB,
    "SRM_COSIM_MAX_ZIP_RATIO": MAX_ZIP_RATIO,
    "SRM_COSIM_MAX_ZIP_ENTRIES": MAX_ZIP_ENTRIES,
}
_MB = 1 << 20
_CHECKED: set[tuple[str, int, int, tuple[float, ...]]] = set()  # per process: archives found sound


class ArchiveError(UserError):
    """An archive or an XML file refused before use; the message names the file and the entry."""


def limit(variable: str) -> float:
    """The limit an environment variable sets (LIMITS gives the variables and their defaults)."""
    text = os.environ.get(variable, "").strip()
    if not text:
        return LIMITS[variable]
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise UserError(f"{variable}={text}: expected a positive number")
    return value


def _name_fault(name: str) -> str | None:
    """Why an entry's name cannot be unpacked inside the target folder, else None."""
    if name.startswith("/"):
        return "is an absolute path; expected a path relative to the archive's root"
    if "\\" in name or re.match(r"^[A-Za-z]:", name):
        return "has a drive letter or a backslash; expected a relative path with forward slashes"
    if ".." in name.split("/"):
        return "leaves the archive's folder ('..'); expected a path inside the archive"
    return None


def _kind_fault(info: zipfile.ZipInfo) -> str | None:
    """Why an entry is not a plain file or folder (the Unix mode in its external attributes)."""
    kind = stat.S_IFMT(info.external_attr >> 16)
    if kind == stat.S_IFLNK:
        return "is a symbolic link; expected regular files and folders only"
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "is a device, pipe or socket; expected regular files and folders only"
    return None


def _size_fault(info: zipfile.ZipInfo, entry_mb: float, ratio: float) -> str | None:
    if info.file_size > entry_mb * _MB:
        return (
            f"unpacks to {info.file_size / _MB:.1f} MB, more than the {entry_mb:g} MB one entry may "
            "(SRM_COSIM_MAX_ENTRY_MB)"
        )
    compressed = max(info.compress_size, 1)
    if info.file_size >= RATIO_FROM_BYTES and info.file_size > ratio * compressed:
        return (
            f"is compressed {info.file_size / compressed:.0f}:1, more than the {ratio:g}:1 an entry may "
            "(SRM_COSIM_MAX_ZIP_RATIO)"
        )
    return None


def check_entries(label: str, entries: Iterable[zipfile.ZipInfo]) -> None:
    """Refuses (ArchiveError) an entry that would land outside the target folder, a link or a
    special file, a name given twice (also as a/./b, or differing only in case), an entry or a
    whole too large, or compressed beyond the ratio. `label` names the archive in the message."""
    entry_mb, total_mb = limit("SRM_COSIM_MAX_ENTRY_MB"), limit("SRM_COSIM_MAX_UNZIPPED_MB")
    ratio = limit("SRM_COSIM_MAX_ZIP_RATIO")
    seen: dict[str, str] = {}
    total = 0
    for info in entries:
        name = info.filename
        fault = _name_fault(name) or _kind_fault(info) or _size_fault(info, entry_mb, ratio)
        if fault:
            raise ArchiveError(f"{label}: entry '{name}' {fault}")
        key = posixpath.normpath(name.rstrip("/")).casefold()
        if key in seen:
            twice = "appears twice" if seen[key] == name else f"names the same file as '{seen[key]}'"
            raise ArchiveError(f"{label}: entry '{name}' {twice}; expected each entry once")
        seen[key] = name
        total += info.file_size
    if total > total_mb * _MB:
        raise ArchiveError(
            f"{label}: unpacks to {total / _MB:.1f} MB, more than the {total_mb:g} MB an archive may "
            "(SRM_COSIM_MAX_UNZIPPED_MB)"
        )


def check_archive(path: str | Path, kind: str = "FMU") -> None:
    """Checks an archive's entries (check_entries) from its central directory, before anything is
    extracted; once per process, file version and limits. `kind` ("FMU", "SSP") opens the message."""
    path = Path(path)
    label = f"{kind} '{path}'"
    version = path.stat()
    key = (str(path.resolve()), version.st_size, version.st_mtime_ns, tuple(limit(v) for v in LIMITS))
    if key in _CHECKED:
        return
    try:
        with zipfile.ZipFile(path) as archive:
            entries = archive.infolist()
    except zipfile.BadZipFile as exc:
        raise ArchiveError(f"{label} is not a readable zip archive: {exc}") from None
    most = limit("SRM_COSIM_MAX_ZIP_ENTRIES")
    if len(entries) > most:
        raise ArchiveError(
            f"{label}: holds {len(entries)} entries, more than the {most:g} an archive may (SRM_COSIM_MAX_ZIP_ENTRIES)"
        )
    check_entries(label, entries)
    _CHECKED.add(key)


def _deepest(root: Any, bound: int) -> int:
    """The element nesting of a tree, counted up to one past `bound`."""
    deepest, stack = 0, [(root, 1)]
    while stack and deepest <= bound:
        element, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in element)
    return deepest


def safe_root(data: bytes, origin: str) -> Any:
    """The root of an XML file parsed without entities, DTD or network, refused (ArchiveError)
    when it has a DTD (<!DOCTYPE>: the only way to entities, external or exponential, and neither
    FMI nor SSP uses one) or nests deeper than MAX_XML_DEPTH. None for a file that is not
    well-formed: its reader says so in its own words."""
    from lxml import etree  # here, not at import: `srm-cosim --help` and a warm run need no lxml before fmpy

    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, huge_tree=False, load_dtd=False, dtd_validation=False
    )
    deep = f"{origin}: elements nested deeper than {MAX_XML_DEPTH} levels; expected a flat FMI or SSP file"
    try:
        tree = etree.parse(io.BytesIO(data), parser)
    except etree.XMLSyntaxError as exc:
        if "depth" in str(exc).lower():  # libxml2 stops at 256 levels by itself
            raise ArchiveError(deep) from None
        return None
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise ArchiveError(
            f"{origin}: declares a DTD (<!DOCTYPE ...>), which may define entities; expected none "
            "(FMI and SSP use none)"
        )
    root = tree.getroot()
    if _deepest(root, MAX_XML_DEPTH) > MAX_XML_DEPTH:
        raise ArchiveError(deep)
    return root


def check_xml(data: bytes, origin: str) -> None:
    """safe_root's checks, for a file another reader parses afterwards."""
    safe_root(data, origin)
