"""The code blocks of the documentation, and how a printed output is compared with a shown one.

Used by ``tests/test_docs.py`` (the Python blocks, scripts and TOML of
``README.md`` and ``docs/*.md``), ``tests/test_notebooks.py`` (the stored
outputs of ``examples/notebooks``) and ``tests/cli/test_cli.py`` (the
``$ lftid ...`` sessions). The rules for writing a page are in
``tests/test_docs.py``; the comparison rule is :func:`output_mismatch`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The pages whose code blocks the tests run: the README and every page of the site.
PAGES = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").rglob("*.md"))]

#: The info strings a fenced block may have.
KINDS = ("python", "console", "toml", "text")

#: A number in printed text: integers are compared as text, the others as floats.
_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?|\b(?:nan|inf)\b")

#: Relative tolerance of a float in a shown output (and its absolute floor near zero).
REL_TOL = 1e-6
ABS_TOL = 1e-12


@dataclass(frozen=True)
class Block:
    """One fenced block of a Markdown page."""

    page: str
    line: int  # of the opening fence, from 1
    kind: str  # the info string's first word ("" when there is none)
    code: str
    before: str  # the text between the previous block (or the page's start) and this one

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(page: str | Path) -> list[Block]:
    """The fenced blocks of a page (fences at the start of a line, ``` or ~~~, 3 or more)."""
    path = ROOT / page
    lines = path.read_text().splitlines()
    out: list[Block] = []
    i, last = 0, 0
    while i < len(lines):
        m = re.match(r"^(`{3,}|~{3,})\s*([^`\s]*)", lines[i])
        if not m:
            i += 1
            continue
        fence = m[1]
        end = next((j for j in range(i + 1, len(lines))
                    if re.fullmatch(re.escape(fence[0]) + f"{{{len(fence)},}}\\s*", lines[j])),
                   None)
        if end is None:
            raise AssertionError(f"{page}:{i + 1}: the block is not closed")
        out.append(Block(str(page), i + 1, m[2], "\n".join(lines[i + 1:end]) + "\n",
                         "\n".join(lines[last:i])))
        i = last = end + 1
    return out


def shown_output(page_blocks: list[Block], index: int) -> Block | None:
    """The output a block shows: the ```text block right after it.

    Right after: nothing but blank lines between the two, or one paragraph
    that ends with a colon ("Output (about 2 s):"). A block without an info
    string counts too, so that its numbers are compared (the test that
    every block says what it is fails on it).
    """
    if index + 1 >= len(page_blocks):
        return None
    nxt = page_blocks[index + 1]
    if nxt.kind not in ("text", ""):
        return None
    between = nxt.before.strip()
    if between and ("\n\n" in between or not between.endswith(":")):
        return None
    return nxt


def _tokens(line: str) -> tuple[str, list[str]]:
    """A line as its text between numbers (runs of blanks as one) and its numbers."""
    numbers = _NUMBER.findall(line)
    text = re.sub(r"\s+", " ", _NUMBER.sub("#", line)).strip()
    return text, numbers


def _same_number(shown: str, printed: str) -> bool:
    if shown == printed:
        return True
    if not any(c in shown + printed for c in ".eEnaif"):
        return False  # integers (counts, steps, indices) as text
    try:
        a, b = float(shown), float(printed)
    except ValueError:
        return False
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL)


def _same_line(shown: str, printed: str) -> bool:
    (t1, n1), (t2, n2) = _tokens(shown), _tokens(printed)
    return t1 == t2 and len(n1) == len(n2) and all(map(_same_number, n1, n2))


def _lines(text: str) -> list[str]:
    lines = [ln.rstrip() for ln in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    while lines and not lines[0]:
        lines.pop(0)
    return lines


def output_mismatch(shown: str, printed: str) -> str | None:
    """None when ``printed`` is what ``shown`` shows; else where they part.

    The rule: line by line, trailing blanks and leading or trailing empty
    lines ignored; within a line the text between numbers is the same (a
    run of blanks counts as one blank, so that a table may realign), and
    the numbers are the same: integers exactly, floats within
    :data:`REL_TOL` (1e-6) relative. A shown line ``...`` stands for any
    number of printed lines (none too).
    """
    want, got = _lines(shown), _lines(printed)

    def match(i: int, j: int) -> bool:
        if i == len(want):
            return j == len(got)
        if want[i].strip() == "...":
            return any(match(i + 1, k) for k in range(j, len(got) + 1))
        return j < len(got) and _same_line(want[i], got[j]) and match(i + 1, j + 1)

    if match(0, 0):
        return None
    for i, line in enumerate(want):
        if line.strip() == "...":
            break
        if i >= len(got) or not _same_line(line, got[i]):
            return (f"line {i + 1}: shown {line!r}, printed "
                    f"{got[i] if i < len(got) else '(nothing)'!r}\nprinted:\n{printed}")
    return f"shown:\n{shown}\nprinted:\n{printed}"


@dataclass(frozen=True)
class Command:
    """One ``$ ...`` line of a ```console block and the output shown below it."""

    block: Block
    command: str  # without the "$ " and a trailing "# comment"
    comment: str
    shown: str


def commands(block: Block) -> list[Command]:
    """The commands of a ```console block, each with the lines up to the next command."""
    found: list[tuple[str, str, list[str]]] = []
    for line in block.code.splitlines():
        if line.startswith("$ "):
            cmd, _, comment = line[2:].partition("#")
            found.append((cmd.strip(), comment.strip(), []))
        elif found:
            found[-1][2].append(line)
    return [Command(block, cmd, comment, "\n".join(lines)) for cmd, comment, lines in found]
