"""The README's Python examples run as written, and print what it shows."""

import contextlib
import io
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run_in_order():
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for code in blocks:
            exec(compile(code, str(README), "exec"), namespace)
    printed = out.getvalue()
    assert "jarratt (order 4, 3 step(s)/iteration)" in printed
    # the automatic strategy's example prints what the README shows
    shown = text[text.index("plain  diverged"):]
    shown = shown[:shown.index("```")]
    assert shown in printed, printed
    for method in ("ql2", "tangent-hyperbolas", "kogan"):
        assert re.search(rf"{method}\s+steps\s+\d+\s+k 4\.000\d+\s+be 0\.4999\d+\s+converged",
                         printed), printed
    assert "flutter of branch" in printed
