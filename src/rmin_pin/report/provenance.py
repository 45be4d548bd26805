"""What a report was computed with, and its tables as CSV.

:func:`provenance` records the package version and git commit, the versions of
Pinocchio, numpy and scipy, the platform, the date and the report's settings
(``provenance.json``). :func:`markdown_tables` reads the Markdown tables of a section
back as rows, so that every table of ``index.md`` is also written as CSV.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import platform
import re
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

__all__ = ["provenance", "markdown_tables", "tables_as_csv"]


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git_commit() -> str | None:
    """The commit of the source tree the package runs from, if it is a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=False,
        )
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def provenance(settings: object, sections: list[str]) -> dict:
    """A JSON-friendly record of what the report was computed with."""
    return {
        "package": "rmin_pin",
        "version": _version("rmin_pin"),
        "git_commit": _git_commit(),
        "python": sys.version.split()[0],
        "pin": _version("pin"),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "matplotlib": _version("matplotlib"),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "settings": (
            dataclasses.asdict(settings)
            if dataclasses.is_dataclass(settings) and not isinstance(settings, type)
            else {}
        ),
        "sections": sections,
        "paper_doi": "10.1115/1.4056765",
    }


def markdown_tables(markdown: str) -> list[list[list[str]]]:
    """The pipe tables of a Markdown text, each as rows of cells (header first); an
    escaped pipe ``\\|`` is part of its cell (``|τ|`` in a header)."""
    tables: list[list[list[str]]] = []
    rows: list[list[str]] = []
    for line in [*markdown.splitlines(), ""]:
        s = line.strip()
        if s.startswith("|") and s.endswith("|") and len(s) > 1:
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", s[1:-1])]
            if not all(set(c) <= set("-: ") and c for c in cells):  # not the separator
                rows.append(cells)
        elif rows:
            tables.append(rows)
            rows = []
    return tables


def tables_as_csv(markdown: str, stem: str, out: Path) -> list[str]:
    """Write each table of ``markdown`` to ``out/tables/<stem>_<k>.csv``; the names."""
    from rmin_pin.files import atomic_write_text

    names = []
    tables = markdown_tables(markdown)
    if tables:
        (out / "tables").mkdir(exist_ok=True)
    for k, rows in enumerate(tables, start=1):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(
            [[c.replace("`", "").replace("**", "") for c in row] for row in rows]
        )
        name = f"tables/{stem}_{k}.csv"
        atomic_write_text(out / name, buf.getvalue())
        names.append(name)
    return names
