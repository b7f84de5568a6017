"""config.toml of a result folder: TOML that the configuration reader gives back unchanged."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from lftid.config import load_config, parse_config
from lftid.io.tomltext import to_toml

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name", ["cubic_damper.toml", "cubic_damper_sweep.toml"])
def test_resolved_examples_read_back_the_same(tmp_path, name):
    cfg = load_config(EXAMPLES / name)
    text = to_toml(cfg.data)
    back = parse_config(text, base_dir=cfg.base_dir)
    assert {k: v for k, v in back.data.items() if k != "source"} == \
        {k: v for k, v in cfg.data.items() if k != "source"}


def test_none_values_are_left_out_and_nesting_is_kept():
    data = {"a": 1, "b": None, "t": {"x": [1.5, 2.0], "y": None, "s": "q\"uote"},
            "arr": [{"k": 1, "z": None}, {"k": 2}]}
    assert tomllib.loads(to_toml(data)) == {"a": 1, "t": {"x": [1.5, 2.0], "s": "q\"uote"},
                                            "arr": [{"k": 1}, {"k": 2}]}
