"""The documentation runs as written and prints what it shows.

The pages are ``README.md`` and every ``docs/**/*.md`` (the site that
``mkdocs build --strict`` makes in ``make test``). How a page is written so
that these tests can check it:

* Every fenced block says what it is: ```python, ```console, ```toml or
  ```text (:data:`docblocks.KINDS`).
* A ```python block runs **alone**, in a fresh namespace, with its own
  imports: a reader can copy any one of them. A block may build on the one
  before it on the same page only when a line ``<!-- continues -->`` stands
  between the two; it then runs in that block's namespace.
* What a block prints is compared with the ```text block right after it
  (nothing but blank lines between, or one paragraph ending with a colon).
  A block that prints and shows no output fails; so does one that shows an
  output and prints something else. The comparison
  (:func:`docblocks.output_mismatch`): line by line, the text between
  numbers the same (runs of blanks count as one), integers the same, floats
  within 1e-6 relative; a shown line ``...`` stands for any number of lines.
  Numbers in an output are never edited by hand: run the block and paste.
* A ```console block holds commands (``$ ...``) with their output below.
  ``$ lftid ...`` commands are run and compared by
  ``tests/cli/test_cli.py::test_documented_session``;
  ``$ .venv/bin/python examples/NAME.py`` runs the example script here
  (in-process, in a temporary folder) and compares its output;
  ``make``, ``pip`` and ``mkdocs`` commands are what ``make test`` itself
  runs and are not run again.
* A ```toml block parses as TOML. One whose introducing paragraph ends in
  ``examples/NAME.toml`` followed by a colon is that file, character for
  character; every configuration in ``examples/`` loads and builds with
  :mod:`lftid.config`.
* Every ``examples/...`` path a page names exists, and every configuration
  a documented ``lftid`` command reads exists (in ``examples/``, or written
  by an earlier command under ``out/``). The README's links resolve (the
  site's pages are checked by ``mkdocs build --strict``).
* No page speaks of the project's issue numbers.
* A block whose code names ``hfb320`` needs the flight data kept beside
  the repository (``shared/data/flight/hfb320``, or ``$LFTID_SHARED``);
  where they are absent it is skipped with the blocks that continue it,
  and so is an example script that reads them.
"""

from __future__ import annotations

import contextlib
import io
import re
import runpy
import shlex
import sys
import tomllib

import matplotlib
import pytest

from tests.docblocks import KINDS, PAGES, ROOT, blocks, commands, output_mismatch, shown_output

matplotlib.use("Agg")

EXAMPLES = ROOT / "examples"
#: Named in the documentation on purpose, and absent: the bad-input example of docs/cli.md.
DELIBERATELY_MISSING = {"examples/no_such.toml"}
#: Commands of ```console blocks that set up or run the project (``make test`` runs them).
NOT_RUN = ("make ", "pip ", ".venv/bin/pip ", "python -m pip ", "mkdocs ", ".venv/bin/mkdocs ")
SCRIPT = re.compile(r"(?:\.venv/bin/)?python3? (examples/\S+\.py)\s*(.*)")


def _hfb320_data_present() -> bool:
    from lftid.cases.hfb320 import load_hfb320

    try:
        load_hfb320()
    except FileNotFoundError:
        return False
    return True


def test_the_pages_are_found():
    assert "README.md" in PAGES and "docs/index.md" in PAGES and "docs/cli.md" in PAGES
    assert len(PAGES) >= 10


@pytest.mark.parametrize("page", PAGES)
def test_every_block_says_what_it_is(page):
    untyped = [b.where for b in blocks(page) if b.kind not in KINDS]
    assert not untyped, f"fenced blocks without one of {KINDS}: {untyped}"


@pytest.mark.parametrize("page", [p for p in PAGES if any(b.kind == "python" for b in blocks(p))])
def test_python_blocks_run_alone_and_print_what_they_show(page, tmp_path, monkeypatch):
    page_blocks = blocks(page)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    namespace: dict = {}
    problems = []
    skipped = False  # a block that needs the HFB-320 data, where it is absent, and its sequels
    ran = 0
    for i, block in enumerate(page_blocks):
        if block.kind != "python":
            continue
        continues = "<!-- continues -->" in block.before
        if not continues:
            namespace = {"__name__": "__main__"}
            skipped = False
        if skipped or ("hfb320" in block.code and not _hfb320_data_present()):
            skipped = True  # the shared flight data live beside the repository, not in it
            continue
        ran += 1
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            try:
                exec(compile(block.code, block.where, "exec"), namespace)
            except Exception as exc:
                problems.append(f"{block.where}: {type(exc).__name__}: {exc}")
                continue
        printed = out.getvalue()
        shown = shown_output(page_blocks, i)
        if shown is None:
            if printed.strip():
                problems.append(f"{block.where} prints, but shows no output:\n{printed}")
            continue
        problem = output_mismatch(shown.code, printed)
        if problem is not None:
            problems.append(f"{block.where} (output at {shown.where}): {problem}")
    assert not problems, "\n\n".join(problems)
    if not ran:
        pytest.skip(f"{page}: every block needs the HFB-320 flight data, which is not here "
                    "(shared/data/flight/hfb320 beside the repository, or $LFTID_SHARED)")


#: Example scripts that take more than about 10 s: their output is compared by ``make bench``.
SLOW_SCRIPTS = {"examples/hfb320_filter_error.py"}


def _scripts():
    for page in PAGES:
        for block in blocks(page):
            if block.kind != "console":
                continue
            for cmd in commands(block):
                m = SCRIPT.fullmatch(cmd.command)
                if m:
                    marks = [pytest.mark.slow] if m[1] in SLOW_SCRIPTS else []
                    yield pytest.param(cmd, m[1], shlex.split(m[2]), id=f"{page}:{m[1]}",
                                       marks=marks)


@pytest.mark.parametrize(("cmd", "script", "args"), list(_scripts()))
def test_example_scripts_print_what_the_pages_show(cmd, script, args, tmp_path, monkeypatch):
    if "hfb320" in script and not _hfb320_data_present():
        pytest.skip("HFB-320 data folder absent")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [script, *args])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            runpy.run_path(str(ROOT / script), run_name="__main__")
        except SystemExit as exc:
            assert exc.code in (0, None), f"{script} exited {exc.code}"
    problem = output_mismatch(cmd.shown, out.getvalue())
    assert problem is None, f"{cmd.block.where} `{cmd.command}`: {problem}"


@pytest.mark.parametrize("page", PAGES)
def test_console_commands_are_run_somewhere(page):
    """Every command shown is one the tests run, or one that ``make test`` runs."""
    for block in blocks(page):
        if block.kind != "console":
            continue
        for cmd in commands(block):
            c = cmd.command
            assert c.startswith("lftid ") or SCRIPT.fullmatch(c) or c.startswith(NOT_RUN), \
                f"{block.where}: no test runs `{c}`"


@pytest.mark.parametrize("page", PAGES)
def test_toml_blocks_parse_and_named_ones_are_the_example_files(page):
    for block in blocks(page):
        if block.kind != "toml":
            continue
        try:
            tomllib.loads(block.code)
        except tomllib.TOMLDecodeError as exc:
            raise AssertionError(f"{block.where}: {exc}") from exc
        m = re.search(r"`(examples/[\w./-]+\.toml)`:\s*$", block.before)
        if m:
            assert (ROOT / m[1]).read_text() == block.code, \
                f"{block.where} differs from {m[1]}"


def _named_paths(text: str) -> set[str]:
    return {m.rstrip(".,:;)") for m in re.findall(r"(?<![\w/.])examples/[\w./*-]+", text)}


def _documentation_texts():
    for page in PAGES:
        yield page, (ROOT / page).read_text()
    for nb in sorted((EXAMPLES / "notebooks").glob("*.ipynb")):
        yield str(nb.relative_to(ROOT)), nb.read_text()


def test_every_example_the_documentation_names_exists():
    missing = []
    for name, text in _documentation_texts():
        missing += [f"{name}: {p}" for p in sorted(_named_paths(text) - DELIBERATELY_MISSING)
                    if not any(ROOT.glob(p))]
    assert not missing, missing


def test_the_readme_links_resolve():
    """The site's pages check their links (``mkdocs build --strict``); the README is not one."""
    links = re.findall(r"\]\(([^)\s]+)\)", (ROOT / "README.md").read_text())
    local = [link.split("#")[0] for link in links if "://" not in link and link.split("#")[0]]
    assert local and all((ROOT / link).exists() for link in local), local


def test_every_configuration_a_documented_command_reads_exists():
    """``lftid flutter typical_section.toml`` named a file that only an HTML comment held."""
    for page in PAGES:
        for block in blocks(page):
            if block.kind != "console":
                continue
            for cmd in commands(block):
                words = cmd.command.split()
                if words[0] != "lftid" or "exit" in cmd.comment:
                    continue
                for w in words[2:]:
                    if w.endswith(".toml") and not w.startswith("out/"):
                        assert (ROOT / w).is_file(), f"{block.where}: `{cmd.command}`: no {w}"


@pytest.mark.parametrize("path", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_example_configurations_load_and_build(path):
    from lftid.config import load_config

    if "hfb320" in path and not _hfb320_data_present():
        pytest.skip("HFB-320 data folder absent")
    cfg = load_config(EXAMPLES / path)
    if cfg.section("model") is None:
        # an analysis of its own (flutter of a section): docs/cli.md runs it
        assert cfg.section("flutter") is not None
    else:
        cfg.build()


def test_no_page_speaks_of_issue_numbers():
    texts = dict(_documentation_texts())
    for extra in ("Makefile", "mkdocs.yml", "docs/make_generic_uav_doc.py"):
        if (ROOT / extra).is_file():
            texts[extra] = (ROOT / extra).read_text()
    for p in EXAMPLES.rglob("*"):
        if p.suffix in (".py", ".toml", ".csv"):
            texts[str(p.relative_to(ROOT))] = p.read_text()
    found = [f"{name}: {m}" for name, text in texts.items()
             for m in re.findall(r"\bissues?\s*#?\d+", text, flags=re.I)]
    assert not found, found


def test_every_page_and_public_module_is_in_the_site():
    yaml = pytest.importorskip("yaml")
    site = yaml.safe_load((ROOT / "mkdocs.yml").read_text().replace("!!python/name:", ""))

    def pages(nav):
        for item in nav:
            value = next(iter(item.values())) if isinstance(item, dict) else item
            yield from (pages(value) if isinstance(value, list) else [value])

    in_nav = set(pages(site["nav"]))
    on_disk = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert in_nav == on_disk
    documented = set()
    for p in (ROOT / "docs" / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: ([\w.]+)", p.read_text(), flags=re.M))
    public = {"lftid", "lftid.estimation", "lftid.estimation.globalization", "lftid.models",
              "lftid.ase", "lftid.analysis", "lftid.cases", "lftid.cases.cubic_damper",
              "lftid.cases.hfb320", "lftid.cases.generic_uav", "lftid.cases.families",
              "lftid.config", "lftid.io.data", "lftid.io.results", "lftid.report"}
    assert public <= documented, public - documented
