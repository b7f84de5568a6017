"""Key paths into a configuration: ``estimate.guess.be``, ``record[*].seed``.

A sweep names the keys it varies by key path (:class:`~lftid.config.Config`
``.with_overrides``); :func:`parse_path` checks one, :func:`set_path` sets a
value there, :func:`expand_shorthand` turns ``guess.be`` into
``estimate.guess.be``.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from .errors import ConfigError

__all__ = ["SWEEP_ROOTS", "expand_shorthand", "parse_path", "set_path"]

_SEGMENT = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_\-]*)(?:\[(?P<idx>\d+|\*)\])?$")

#: The sections a sweep may vary.
SWEEP_ROOTS = ("model", "record", "estimate", "simulate")

Segment = tuple[str, int | str | None]


def expand_shorthand(path: str) -> str:
    """``method`` and ``guess.X`` stand for ``estimate.method`` and ``estimate.guess.X``."""
    if path == "method":
        return "estimate.method"
    if path.startswith("guess."):
        return "estimate." + path
    return path


def parse_path(path: str, key: str) -> list[Segment]:
    """The segments ``(name, index)`` of a key path (index: an int, ``"*"`` or None).

    Raises
    ------
    ConfigError
        At ``key`` (where the path was given) for a malformed path or one
        outside :data:`SWEEP_ROOTS`.
    """
    segs: list[Segment] = []
    for part in path.split("."):
        m = _SEGMENT.match(part)
        if not m:
            raise ConfigError(key, f"{path!r} is not a key path such as "
                                   "\"estimate.guess.be\" or \"record[0].seed\".")
        idx = m["idx"]
        segs.append((m["key"], None if idx is None else ("*" if idx == "*" else int(idx))))
    if segs[0][0] not in SWEEP_ROOTS:
        raise ConfigError(key, f"a sweep varies keys under {list(SWEEP_ROOTS)}; {path!r} "
                               "is not one.")
    if segs[0][0] == "record" and segs[0][1] is None:
        raise ConfigError(key, "say which record: \"record[0]....\" or \"record[*]....\".")
    if len(segs) < 2:
        raise ConfigError(key, f"{path!r} names a whole section; name a key inside it.")
    return segs


def set_path(raw: dict[str, Any], path: str, value: Any, key: str) -> None:
    """Set ``value`` at ``path`` in ``raw`` (in place); ``[*]`` sets every element.

    Tables on the way are created; lists must exist.

    Raises
    ------
    ConfigError
        At ``key`` when the path does not fit ``raw``.
    """
    segs = parse_path(path, key)
    if segs[0][0] == "record" and "record" not in raw:
        raise ConfigError(key, "the configuration has no [[record]] tables to vary; write "
                               "the record out.")
    _assign(raw, segs, 0, value, path, key)


def _assign(node: Any, segs: list[Segment], i: int, value: Any, path: str, key: str) -> None:
    name, idx = segs[i]
    last = i == len(segs) - 1
    if not isinstance(node, dict):
        raise ConfigError(key, f"cannot set {path!r}: {'.'.join(s for s, _ in segs[:i])} "
                               "is not a table.")
    if idx is None:
        if last:
            node[name] = copy.deepcopy(value)
        else:
            _assign(node.setdefault(name, {}), segs, i + 1, value, path, key)
        return
    seq = node.get(name)
    if isinstance(seq, dict):
        seq = node[name] = [seq]
    if not isinstance(seq, list):
        raise ConfigError(key, f"cannot set {path!r}: there is no list {name!r}.")
    for j in range(len(seq)) if idx == "*" else [idx]:
        if j >= len(seq):
            raise ConfigError(key, f"{name}[{j}] does not exist; there are {len(seq)}.")
        if last:
            seq[j] = copy.deepcopy(value)
        else:
            _assign(seq[j], segs, i + 1, value, path, key)
