"""The resolved configuration of each example, with machine paths as placeholders.

Shared by the test that compares against the stored files in ``resolved/``
(written once from the code before the configuration became a package) and
by the script that wrote them.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

from lftid.cases.hfb320 import hfb320_data_path
from lftid.config import load_config, parse_config

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RESOLVED = Path(__file__).resolve().parent / "resolved"
#: The examples the code before the package could read (estimations and sweeps);
#: the later ones (a flutter analysis) are built by tests/test_docs.py.
NAMES = sorted(p.stem for p in RESOLVED.glob("*.json"))
HFB320_FILE = "../../shared/data/flight/hfb320/hfb320_1_10.asc"


def _replace(node: Any, subs: dict[str, str]) -> Any:
    if isinstance(node, dict):
        return {k: _replace(v, subs) for k, v in node.items()}
    if isinstance(node, list):
        return [_replace(v, subs) for v in node]
    if isinstance(node, str):
        for old, new in subs.items():
            node = node.replace(old, new)
    return node


def resolved(name: str) -> dict[str, Any]:
    """The built, resolved configuration of ``examples/<name>.toml``, paths as placeholders.

    The HFB-320 data lie outside the repository: the example's relative path
    is pointed at wherever :func:`hfb320_data_path` finds them.
    """
    path = EXAMPLES / f"{name}.toml"
    text = path.read_text(encoding="utf-8")
    subs = {str(EXAMPLES): "{EXAMPLES}"}
    if HFB320_FILE in text:
        data = str(hfb320_data_path())  # FileNotFoundError: the caller skips
        text = text.replace(HFB320_FILE, data)
        # the configuration resolves its paths (symlinks too): both spellings
        subs = {str(Path(data).resolve()): "{HFB320}", data: "{HFB320}", **subs}
    cfg = parse_config(text, base_dir=EXAMPLES, source=path)
    return _replace(cfg.build().config, subs)


def ordered(data: Any) -> str:
    """JSON text keeping key order: equal texts mean equal values in the same order."""
    return json.dumps(data, indent=1)


def load_stored(name: str) -> dict[str, Any]:
    return tomllib.loads((RESOLVED / f"{name}.toml").read_text(encoding="utf-8"))


if __name__ == "__main__":  # writes the stored files; run once, before a change
    from lftid.config import to_toml

    assert load_config  # the module under test is importable
    for n in NAMES:
        data = resolved(n)
        (RESOLVED / f"{n}.toml").write_text(to_toml(data), encoding="utf-8")
        (RESOLVED / f"{n}.json").write_text(ordered(data) + "\n", encoding="utf-8")
