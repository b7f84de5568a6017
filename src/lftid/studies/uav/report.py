"""The study's Markdown and JSON output: tables, numbers, ``report.md`` and ``results.json``.

``report.html``, the same results as one page, is :mod:`.page`'s.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from lftid.io.atomic import atomic_write_text
from lftid.io.jsonable import to_jsonable

from .page import write_uav_page
from .state import _Study


def _write(st: _Study) -> dict[str, Any]:
    """Write ``results.json``, ``report.md`` and ``report.html``; returns results.json's."""
    t = st.timings
    st.md += ["## Timings", "",
              _md_table(["stage", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in t.items()]),
              ""]
    if st.notes:
        st.md += ["Notes: " + "; ".join(st.notes) + ".", ""]
    doc = _clean(st.results)
    atomic_write_text(st.out / "results.json", json.dumps(doc, indent=1, allow_nan=False))
    atomic_write_text(st.out / "report.md", "\n".join(st.md))
    write_uav_page(st.out, doc)  # the same results as one HTML page (`lftid report`)
    return doc


def _md_table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table: header ``head``, one line per row."""
    lines = ["| " + " | ".join(str(h) for h in head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _num(v: float) -> str:
    """A number as the tables print it, ``-`` when not finite."""
    return "-" if not np.isfinite(v) else f"{v:g}"


def _clean(obj: Any) -> Any:
    """JSON-ready: numpy scalars and arrays to Python, non-finite floats to None."""
    return to_jsonable(obj, strict=True)
