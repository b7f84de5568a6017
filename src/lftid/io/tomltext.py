"""Plain data as TOML text: what result folders write as ``config.toml``.

The resolved configuration is plain data (tables, lists, numbers, strings,
booleans), with None where a value is unset; TOML has no null, so those
keys are left out, which is what reading the file back with
:func:`lftid.config.load_config` expects.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import tomli_w

from .jsonable import to_jsonable

__all__ = ["to_toml"]


def to_toml(data: Mapping[str, Any]) -> str:
    """TOML text of nested tables, lists and scalars; keys whose value is None are left out.

    :func:`tomllib.loads` of the text gives back the data without those keys.

    Raises
    ------
    TypeError
        For a value TOML cannot hold (None inside a list, a list mixing
        tables and scalars).
    """
    return tomli_w.dumps(_without_none(to_jsonable(data)))


def _without_none(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _without_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_without_none(x) for x in v]
    return v
