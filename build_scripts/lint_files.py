#!/usr/bin/env python3
"""The repository's text hygiene, checked on every tracked text file: ASCII only (Markdown may
use UTF-8 for the paper's symbols), no tabs (except in Makefiles), no trailing whitespace, a final
newline, LF line ends. Like Reference-FMUs'
lint_files.py; ruff, mypy and clang-format check the code itself (`make lint`).

    python build_scripts/lint_files.py            # the files git tracks
    python build_scripts/lint_files.py FILE ...   # just these
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEXT_SUFFIXES = {".c", ".h", ".py", ".md", ".toml", ".xml", ".txt", ".csv", ".json", ".cfg", ".yml", ".yaml", ""}
TABS_ALLOWED = {"Makefile"}
UTF8_ALLOWED = {".md"}
SKIPPED = {".png", ".fmu", ".ssp", ".zip"}


def tracked_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / name for name in out.decode().split("\0") if name]


def problems(path: Path) -> list[str]:
    """The hygiene faults of one file, each as `path:line: what`."""
    if path.suffix in SKIPPED or path.suffix not in TEXT_SUFFIXES:
        return []
    data = path.read_bytes()
    name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    found = []
    if path.suffix in UTF8_ALLOWED:
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as exc:
            found.append(f"{name}: not valid UTF-8 at byte {exc.start}")
    if b"\r" in data:
        found.append(f"{name}: carriage return (use LF line ends)")
    if data and not data.endswith(b"\n"):
        found.append(f"{name}: no newline at the end of the file")
    for number, line in enumerate(data.split(b"\n"), start=1):
        if path.suffix not in UTF8_ALLOWED and any(byte > 127 for byte in line):
            column = next(k for k, byte in enumerate(line) if byte > 127) + 1
            found.append(f"{name}:{number}:{column}: non-ASCII character")
        if b"\t" in line and path.name not in TABS_ALLOWED:
            found.append(f"{name}:{number}: tab character")
        if line.rstrip(b"\r") != line.rstrip():
            found.append(f"{name}:{number}: trailing whitespace")
    return found


def main(argv: list[str]) -> int:
    files = [Path(a).resolve() for a in argv] if argv else tracked_files()
    faults = [p for path in files if path.is_file() for p in problems(path)]
    for fault in faults:
        print(fault)
    print(f"lint_files: {len(files)} files, {len(faults)} problems", file=sys.stderr)
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
