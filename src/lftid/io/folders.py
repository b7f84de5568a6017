"""Result folders and their kinds: one kind of lftid result per folder, never two mixed.

Every folder a command writes records which kind of result it holds in a
small marker file, ``.lftid.json``::

    {"schema": "lftid.folder", "schema_version": 1, "kind": "estimate",
     "command": "lftid estimate", "created": "2026-..."}

written atomically when the command starts, before any result: an
interrupted run (a sweep, the demo study) is recognised by its folder too.
:func:`claim` is what each command calls first: a folder that is absent,
empty or of the same kind is the command's (a sweep or the study then
resumes from its files, as before); a folder of another kind, or a
non-empty folder that is not an lftid result folder, is refused with a
:class:`FolderError` naming the folder, the kind found and the kind wanted,
unless ``force``: then lftid's own files are cleared from it first (the
files that kind writes, by name; any other file is left alone).

Folders written before the marker existed are recognised by their files:
``result.json`` (its ``kind``), ``sweep.json`` (an unfinished sweep), the
demo's ``results.json`` (the study, quick or full, or the cubic example)
and the study's ``sweeps/`` folder (an interrupted study).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .atomic import atomic_write_text
from .lock import LOCK_FILE

__all__ = ["FOLDER_KINDS", "MARKER_FILE", "FolderError", "claim", "clear", "folder_kinds"]

MARKER_FILE = ".lftid.json"
_SCHEMA = "lftid.folder"
_SCHEMA_VERSION = 1

#: The kinds of result folder, with the command that writes each and what it holds.
FOLDER_KINDS: dict[str, tuple[str, str]] = {
    "estimate": ("lftid estimate", "an estimation"),
    "simulate": ("lftid simulate", "a simulation"),
    "sweep": ("lftid sweep", "a sweep"),
    "identifiability": ("lftid identifiability", "an identifiability analysis"),
    "flutter": ("lftid flutter", "a flutter analysis"),
    "demo": ("lftid demo", "the demo's UAV study"),
    "demo-complete": ("lftid demo --complete", "the demo's complete UAV study"),
    "demo-quick": ("lftid demo --quick", "the demo's quick UAV study"),
    "demo-cubic": ("lftid demo --cubic", "the demo's cubic-damper example"),
}

# What each kind writes, by name ("*" a pattern, "/" a folder): what `clear`
# removes. result.json and the others as in lftid.io.results (not imported:
# that module sits in a higher layer).
_RESULT = ("result.json", "arrays.npz", "config.toml", "report.html")
_STUDY = ("results.json", "report.md", "report.html", "*.png", "sweeps/")
_FILES: dict[str, tuple[str, ...]] = {
    "estimate": _RESULT,
    "simulate": (*_RESULT, "record*.csv"),
    "sweep": (*_RESULT, "sweep.json", "runs/"),
    "identifiability": _RESULT,
    "flutter": _RESULT,
    "demo": _STUDY,
    "demo-complete": _STUDY,
    "demo-quick": _STUDY,
    "demo-cubic": ("results.json", "report.html"),
}


class FolderError(ValueError):
    """An output folder that holds another kind of result (or other files)."""


@dataclass(frozen=True)
class _Found:
    """What a folder holds: the kinds it may be (empty: not lftid's) and its entries."""

    kinds: tuple[str, ...]
    entries: tuple[str, ...]


def _describe(kind: str) -> str:
    command, what = FOLDER_KINDS[kind]
    return f"{what} (`{command}`, kind {kind!r})"


def _entries(folder: Path) -> tuple[str, ...]:
    """The folder's entries, less the marker, the lock and the temporary files of atomic writes."""
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.name + ("/" if p.is_dir() else "") for p in folder.iterdir()
                        if p.name not in (MARKER_FILE, LOCK_FILE)
                        and not (p.name.startswith(".") and p.name.endswith(".tmp"))))


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None


def _marked(folder: Path) -> str | None:
    """The kind the marker records (None: no readable marker)."""
    doc = _json(folder / MARKER_FILE)
    if isinstance(doc, dict) and doc.get("schema") == _SCHEMA \
            and doc.get("kind") in FOLDER_KINDS:
        return doc["kind"]
    return None


def _recognised(folder: Path) -> tuple[str, ...]:
    """The kinds an unmarked folder may be, from its files (written by an older lftid)."""
    doc = _json(folder / "result.json")
    if isinstance(doc, dict) and doc.get("schema") == "lftid.result" \
            and doc.get("kind") in _FILES:
        return (doc["kind"],)
    doc = _json(folder / "sweep.json")
    if isinstance(doc, dict) and doc.get("schema") == "lftid.sweep":
        return ("sweep",)
    doc = _json(folder / "results.json")
    if isinstance(doc, dict) and "table4" in doc:
        if doc.get("quick"):
            return ("demo-quick",)
        return ("demo-complete",) if doc.get("version") == "complete" else ("demo",)
    if isinstance(doc, dict) and doc and all(isinstance(v, dict) and "status" in v
                                             for v in doc.values()):
        return ("demo-cubic",)
    if (folder / "sweeps").is_dir():
        return ("demo", "demo-complete", "demo-quick")  # an interrupted study, of any size
    return ()


def folder_kinds(folder: str | os.PathLike) -> tuple[str, ...]:
    """The kinds of result the folder holds: one, two for an old interrupted study, or none.

    None (an empty tuple) for a folder that is absent, empty, or not an
    lftid result folder.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return ()
    marked = _marked(folder)
    return (marked,) if marked is not None else _recognised(folder)


def _found(folder: Path) -> _Found:
    return _Found(folder_kinds(folder), _entries(folder))


def clear(folder: str | os.PathLike, kind: str) -> list[str]:
    """Remove the files a result of ``kind`` consists of from ``folder``; their names.

    Only lftid's files go (by the names that kind writes) and the marker;
    anything else in the folder is left as it is.
    """
    folder = Path(folder)
    removed: list[str] = []
    for pattern in _FILES[kind]:
        if pattern.endswith("/"):
            target = folder / pattern[:-1]
            if target.is_dir():
                shutil.rmtree(target)
                removed.append(pattern)
            continue
        for p in sorted(folder.glob(pattern)):
            if p.is_file():
                p.unlink()
                removed.append(p.name)
    with contextlib.suppress(FileNotFoundError):
        (folder / MARKER_FILE).unlink()
    return removed


def _listing(entries: tuple[str, ...], limit: int = 4) -> str:
    shown = ", ".join(entries[:limit])
    return shown + (f" and {len(entries) - limit} more" if len(entries) > limit else "")


def claim(folder: str | os.PathLike, kind: str, *, force: bool = False) -> list[str]:
    """Make ``folder`` the result folder of ``kind``, or refuse; what ``force`` cleared.

    Parameters
    ----------
    folder : path-like
        The output folder (made if absent).
    kind : str
        One of :data:`FOLDER_KINDS`: what the command is about to write.
    force : bool
        Clear lftid's files of whatever result the folder holds (the same
        kind included: a fresh start) instead of refusing another kind.

    Returns
    -------
    list of str
        The names ``force`` removed (empty when it removed nothing).

    Raises
    ------
    FolderError
        Without ``force``, when the folder holds a result of another kind,
        or is not empty and holds no lftid result: naming the folder, what
        it holds and the kind wanted.
    """
    if kind not in FOLDER_KINDS:
        raise ValueError(f"`kind` must be one of {list(FOLDER_KINDS)}, got {kind!r}.")
    folder = Path(folder)
    found = _found(folder)
    removed: list[str] = []
    if force:
        for k in found.kinds:
            removed += [n for n in clear(folder, k) if n not in removed]
    elif found.entries and kind not in found.kinds:
        raise FolderError(_refusal(folder, found, kind))
    folder.mkdir(parents=True, exist_ok=True)
    if _marked(folder) != kind:
        _write_marker(folder, kind)
    return removed


def _refusal(folder: Path, found: _Found, kind: str) -> str:
    """The one line that says why ``folder`` is not written, and what to do."""
    if found.kinds:
        holds = " or ".join(_describe(k) for k in found.kinds)
        remedy = f"pass --force to clear lftid's files from {folder} first"
    else:
        holds = f"other files, not an lftid result ({_listing(found.entries)})"
        remedy = "pass --force to write into it (its other files are left alone)"
    return (f"{folder} holds {holds}; this run writes {_describe(kind)}: choose another "
            f"--out, or {remedy}.")


def _write_marker(folder: Path, kind: str) -> None:
    doc = {"schema": _SCHEMA, "schema_version": _SCHEMA_VERSION, "kind": kind,
           "command": FOLDER_KINDS[kind][0],
           "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}
    atomic_write_text(folder / MARKER_FILE, json.dumps(doc, indent=1) + "\n")
