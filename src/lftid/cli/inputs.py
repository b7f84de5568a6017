"""Argument plumbing: a command's configuration read, built, and its output folder.

Errors name the configuration file as the user gave it (``(in exp/osc.toml)``,
relative where it was given relative), whether found when the file is read,
when it is built or when a sweep's runs are built, and the data files it
reads the same way: relative to the working folder when the configuration
was named relative (they are absolute in the resolved configuration).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..analysis.sweep import SweepTask, tasks_from_config
from ..config import ConfigError, load_config
from ..io.data import DataError

if TYPE_CHECKING:
    from ..config import Config, Experiment

__all__ = ["build", "load", "out_dir", "section", "sweep_tasks", "with_memory_limit"]


def load(config: str) -> Config:
    """The configuration file ``config``; its errors name the file."""
    try:
        return load_config(config)
    except ConfigError as exc:
        if str(exc).startswith(str(config)) or not exc.key:
            raise
        raise ConfigError(exc.key, f"{exc.problem} (in {config})") from None


def with_memory_limit(cfg: Config, limit: str | None) -> Config:
    """``cfg`` with ``[estimate] memory_limit`` set to ``--memory-limit`` (checked by click)."""
    if limit is None:
        return cfg
    data = copy.deepcopy(cfg.data)
    data.setdefault("estimate", {})["memory_limit"] = limit
    return dataclasses.replace(cfg, data=data)


def build(cfg: Config, config: str, **kw: Any) -> Experiment:
    """``cfg.build(**kw)``; its errors name ``config``, the file as given."""
    with _named(cfg, config):
        return cfg.build(**kw)


def sweep_tasks(cfg: Config, config: str) -> list[SweepTask]:
    """The runs of the ``[sweep]`` grid, each built and checked; errors name ``config``."""
    with _named(cfg, config):
        return tasks_from_config(cfg)


@contextlib.contextmanager
def _named(cfg: Config, config: str) -> Iterator[None]:
    """Errors of the block with the file as given and its data files as the user names them."""
    try:
        yield
    except ConfigError as exc:
        raise ConfigError(exc.key, f"{_as_given(exc.problem, cfg, config)} (in {config})") \
            from None
    except DataError as exc:
        raise DataError(_as_given(str(exc), cfg, config)) from None


def _as_given(text: str, cfg: Config, config: str) -> str:
    """``text`` with the absolute paths of the configuration's files shown as the user would.

    Relative to the working folder when ``config`` was given relative and the
    file lies below that folder; absolute otherwise.
    """
    if Path(config).is_absolute():
        return text
    here = Path.cwd().resolve()
    spec = [cfg.data.get("model") or {}, *(cfg.data.get("record") or [])]
    for f in sorted({s["file"] for s in spec if isinstance(s.get("file"), str)}, key=len,
                    reverse=True):  # longest first: one path may start another
        p = Path(f)
        if p.is_absolute() and p.is_relative_to(here):
            text = text.replace(f, os.path.relpath(p, here))
    return text


def section(cfg: Config, name: str, config: str) -> dict[str, Any]:
    """The resolved ``[name]`` table, which the command needs."""
    sec = cfg.data.get(name)
    if sec is None:
        raise ConfigError("", f"{config}: the configuration has no [{name}] table.")
    return sec


def out_dir(out: Path | None, cfg: Config, command: str) -> Path:
    """``--out``, or ``out/<config stem>/<command>``."""
    if out is not None:
        return out
    stem = cfg.source.stem if cfg.source is not None else "experiment"
    return Path("out") / stem / command
