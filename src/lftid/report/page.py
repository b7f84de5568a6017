"""The parts every lftid HTML page shares: the skeleton, the style sheet, tables, figures.

One home for them, so that the page of a result folder (:mod:`lftid.report.html`)
and the page of a study (:mod:`lftid.studies.pages`) look alike and stay
self-contained: figures are PNG images embedded as ``data:`` URIs, the
style sheet is inline, and nothing is fetched when a page is opened.

Cells and texts are HTML-escaped; a :class:`Markup` string is inserted as it is
(a status badge inside a table cell, say).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from . import plots

__all__ = [
    "CSS",
    "Markup",
    "badge",
    "cell",
    "details",
    "document",
    "escape",
    "file_links",
    "heading",
    "img",
    "img_file",
    "img_png",
    "link",
    "num",
    "relative_href",
    "source_line",
    "status_line",
    "table",
]

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 70em; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom:
1px solid #ddd; padding-bottom: 0.2em; } h3 { margin-bottom: 0.3em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
.status { display: inline-block; padding: 0.15em 0.6em; border-radius: 0.3em;
          color: white; font-weight: bold; }
.ok { background: #2e7d32; } .bad { background: #c62828; } .warn { background: #ef6c00; }
.none { background: #757575; }
.muted { color: #666; } img { max-width: 100%; } pre { background: #f7f7f7; padding: 0.8em;
overflow-x: auto; font-size: 0.85em; border: 1px solid #e3e3e3; }
details { margin: 0.6em 0; } summary { cursor: pointer; font-weight: bold; }
td.map { text-align: center; min-width: 2.2em; } td.conv { background: #e8f5e9; }
td.fail { background: #eeeeee; }
tr.paper td { background: #f6f8fb; color: #445; }
nav ol { columns: 2; margin: 0.4em 0 1em; } nav { font-size: 0.92em; }
ul.warnings li { color: #8a4b00; }
"""


class Markup(str):
    """A string of HTML that :func:`table` and :func:`document` insert without escaping."""


def escape(v: Any) -> str:
    """``v`` as HTML text: a :class:`Markup` as it is, anything else escaped."""
    return v if isinstance(v, Markup) else html.escape(str(v))


def document(title: str, body: Sequence[str], *, contents: bool = False) -> str:
    """The whole page: ``<!DOCTYPE html>``, the inline style sheet, ``body`` in order.

    Parameters
    ----------
    title : str
        The window's title (escaped here).
    body : sequence of str
        HTML fragments, in order.
    contents : bool
        Put a list of links to the sections (the ``<h2>`` made by
        :func:`heading`) before the first of them.
    """
    parts = list(body)
    found = [(k, m.group(1), m.group(2)) for k, p in enumerate(parts)
             if (m := re.match(r"<h2 id='([^']+)'>(.*)</h2>$", p))]
    if contents and found:
        nav = ("<nav><ol>" + "".join(f"<li><a href='#{i}'>{t}</a></li>" for _, i, t in found)
               + "</ol></nav>")
        parts.insert(found[0][0], nav)
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")


def heading(title: str, anchor: str | None = None) -> str:
    """A section's ``<h2>`` with an ``id`` (from the title unless ``anchor``) to link to."""
    slug = anchor or re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"
    return f"<h2 id='{html.escape(slug)}'>{html.escape(title)}</h2>"


def link(href: str, text: str) -> str:
    """An ``<a>``: ``href`` and ``text`` escaped."""
    return f"<a href='{html.escape(href)}'>{html.escape(text)}</a>"


def relative_href(target: str | os.PathLike, page_folder: str | os.PathLike) -> str:
    """The link from a page in ``page_folder`` to the file ``target``.

    Relative, so that a folder moved with its page keeps its links; POSIX
    separators, as URLs want.
    """
    rel = os.path.relpath(Path(target).resolve(), Path(page_folder).resolve())
    return Path(rel).as_posix()


def file_links(folder: str | os.PathLike, page_folder: str | os.PathLike,
               names: Sequence[str]) -> list[str]:
    """Links to those of the files ``names`` of ``folder`` that exist, from a page elsewhere."""
    folder = Path(folder)
    return [link(relative_href(folder / n, page_folder), n) for n in names
            if (folder / n).is_file()]


def source_line(folder: str | os.PathLike, page_folder: str | os.PathLike,
                files: Sequence[str], extra: Sequence[str] = ()) -> str:
    """The muted line under a title: when the first of ``files`` was written, the folder,
    ``extra`` fragments (HTML) and links to those ``files`` that exist."""
    folder = Path(folder)
    first = folder / files[0] if files else None
    when = (_dt.datetime.fromtimestamp(first.stat().st_mtime, _dt.UTC)
            .isoformat(timespec="seconds") if first is not None and first.is_file() else "?")
    parts = [*extra, f"written {escape(when)}", f"folder <code>{escape(folder)}</code>"]
    links = file_links(folder, page_folder, files)
    if links:
        parts.append("files: " + ", ".join(links))
    return f"<p class='muted'>{' &middot; '.join(parts)}</p>"


def img(fig: Any, alt: str = "figure") -> str:
    """A matplotlib figure as an embedded PNG, in its own paragraph."""
    return img_png(plots.figure_png(fig), alt)


def img_png(data: bytes, alt: str = "figure") -> str:
    """PNG bytes as an embedded image, in its own paragraph."""
    b64 = base64.b64encode(data).decode("ascii")
    return f"<p><img alt='{html.escape(alt)}' src='data:image/png;base64,{b64}'></p>"


def img_file(path: str | os.PathLike, alt: str | None = None) -> str:
    """A PNG file embedded in the page (so that the page can be moved without it)."""
    p = Path(path)
    return img_png(p.read_bytes(), alt or p.stem)


def table(head: Sequence[Any], rows: Iterable[Sequence[Any]], left: Sequence[int] = (),
          row_class: Sequence[str | None] | None = None) -> str:
    """A table: the header ``head``, then ``rows``; columns ``left`` aligned left.

    ``row_class`` gives each row a CSS class (``"paper"``: the paper's rows).
    """
    def one(tag: str, j: int, v: Any) -> str:
        cls = " class='l'" if j in left else ""
        return f"<{tag}{cls}>{escape(v)}</{tag}>"

    rows = list(rows)
    classes = list(row_class) if row_class is not None else [None] * len(rows)
    h = "".join(one("th", j, v) for j, v in enumerate(head))
    b = "".join((f"<tr class='{c}'>" if c else "<tr>")
                + "".join(one("td", j, v) for j, v in enumerate(r)) + "</tr>"
                for r, c in zip(rows, classes, strict=True))
    return f"<table><tr>{h}</tr>{b}</table>"


def details(summary: str, inner: str) -> str:
    """A folded block: ``summary`` (escaped) opens ``inner`` (HTML)."""
    return f"<details><summary>{html.escape(summary)}</summary>{inner}</details>"


def badge(text: str, cls: str) -> Markup:
    """A coloured label (``cls``: ``ok``, ``warn``, ``bad`` or ``none``)."""
    return Markup(f"<span class='status {cls}'>{html.escape(text)}</span>")


def status_line(status: str, message: str, cls: str | None = None) -> str:
    """A paragraph: the status as a badge (green when converged), then ``message``."""
    cls = cls or {"converged": "ok", "success": "ok", "max_steps": "warn"}.get(status, "bad")
    return f"<p>{badge(status, cls)} {html.escape(message)}</p>"


def num(v: Any, fmt: str = ".8g") -> str:
    """A number as tables print it; empty for None, as it is when not a number."""
    if v is None:
        return ""
    try:
        return format(float(v), fmt)
    except (TypeError, ValueError):
        return str(v)


def cell(v: Any) -> str:
    """A JSON value as a table cell: floats to 6 digits, None empty."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if v is None:
        return ""
    return str(v)
