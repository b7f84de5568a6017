"""The one error of a configuration: :class:`ConfigError`, naming the key path at fault.

Validation by the pydantic models of :mod:`lftid.config.schema` reports
where a problem is as a location tuple (``("record", 0, "file")``);
:func:`from_validation` turns the first problem into a :class:`ConfigError`
whose key is the dotted path (``record[0].file``) and whose text says what
is wrong in the words the command line prints (``lftid: error: ...``), with
a did-you-mean (:func:`lftid.names.suggest`) for an unknown key.
"""

from __future__ import annotations

import json
import re
import types
import typing
from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel, ValidationError

from ..names import KeyedError, suggest

__all__ = ["ConfigError", "from_validation", "join", "kind_of", "quote"]


class ConfigError(KeyedError):
    """An invalid experiment configuration.

    Attributes
    ----------
    key : str
        The key path at fault, e.g. ``record[0].file`` (empty for the file
        as a whole).
    problem : str
        What is wrong, in words.
    """


def kind_of(v: Any) -> str:
    """What a TOML value is, in words (``"a table"``, ``"a string"``...)."""
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean",
            int: "an integer", float: "a number"}.get(type(v), type(v).__name__)


def quote(k: str) -> str:
    """A key as it is written in a key path: bare, or quoted when it needs to be."""
    return k if re.fullmatch(r"[A-Za-z0-9_\-]+", k) else json.dumps(k)


def join(key: str, k: str) -> str:
    """The key path of ``k`` inside the table at ``key``."""
    return f"{key}.{quote(k)}" if key else quote(k)


def key_path(prefix: str, loc: Sequence[str | int]) -> str:
    """``("record", 0, "file")`` below ``prefix`` as ``record[0].file``."""
    key = prefix
    for part in loc:
        key = f"{key}[{part}]" if isinstance(part, int) else join(key, str(part))
    return key


def _unwrap(tp: Any) -> Any:
    """The type inside ``Annotated[...]`` and ``X | None``."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
            tp = models[0] if models else args[0]
        else:
            return tp


def _keys_at(schema: type[BaseModel], loc: Sequence[str | int]) -> list[str]:
    """The keys of the table at ``loc`` of ``schema`` (empty where unknown)."""
    tp: Any = schema
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = next((f for n, f in tp.model_fields.items()
                          if (f.alias or n) == part), None)
            if field is None:
                return []
            tp = field.annotation
        elif typing.get_origin(tp) in (list, dict):
            tp = typing.get_args(tp)[-1]
        else:
            return []
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [f.alias or n for n, f in tp.model_fields.items()]
    return []


def _problem(err: Any, schema: type[BaseModel]) -> tuple[tuple, str]:
    """The location and the message of one pydantic error."""
    loc, v, kind = tuple(err["loc"]), err.get("input"), err["type"]
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden":
        allowed = _keys_at(schema, loc[:-1])
        return loc, f"unknown key{suggest(loc[-1], allowed)}; expected one of {allowed}."
    if kind == "missing":
        return loc, "is required."
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return loc, f"must be a table, got {kind_of(v)}."
    if kind == "list_type":
        return loc, f"must be a list, got {kind_of(v)} {v!r}."
    if kind in ("float_type", "float_parsing"):
        return loc, f"must be a number, got {kind_of(v)} {v!r}."
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return loc, f"must be an integer, got {kind_of(v)} {v!r}."
    if kind == "bool_type":
        return loc, f"must be true or false, got {kind_of(v)} {v!r}."
    if kind == "string_type":
        return loc, f"must be a string, got {kind_of(v)} {v!r}." if v is not None \
            else "is required."
    if kind == "finite_number":
        return loc, f"must be a finite number, got {v!r}."
    # The validators of lftid.config.schema word their own problems, and may
    # point below the value they check (ctx["at"], e.g. "[0][1]").
    return (*loc, *ctx.get("at", ())), err["msg"]


def from_validation(exc: ValidationError, schema: type[BaseModel], prefix: str = "") \
        -> ConfigError:
    """The first problem of a failed validation of ``schema`` as a :class:`ConfigError`.

    Parameters
    ----------
    exc : ValidationError
    schema : pydantic model class
        The model that was validated (it tells the keys an unknown key
        could have meant).
    prefix : str
        Key path of the validated table in the whole file (``"record[0]"``).
    """
    errors = exc.errors()
    # An unknown key first: a misspelt key also makes its correct spelling missing.
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc, problem = _problem(first, schema)
    key = key_path(prefix, loc)
    return ConfigError(key or ("(top level)" if not loc else ""), problem)
