"""Argument plumbing: a command's configuration read, built, and its output folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import ConfigError, load_config

if TYPE_CHECKING:
    from ..config import Config, Experiment

__all__ = ["build", "load", "out_dir", "section"]


def load(config: str) -> Config:
    """The configuration file ``config``; its errors name the file."""
    try:
        return load_config(config)
    except ConfigError as exc:
        if str(exc).startswith(str(config)) or not exc.key:
            raise
        raise ConfigError(exc.key, f"{exc.problem} (in {config})") from None


def build(cfg: Config, **kw: Any) -> Experiment:
    """``cfg.build(**kw)``; its errors name the file."""
    try:
        return cfg.build(**kw)
    except ConfigError as exc:
        where = cfg.source or "the configuration"
        raise ConfigError(exc.key, f"{exc.problem} (in {where})") from None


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
