"""Table 4's figure: drawn where its cells differ, a sentence where they all say the same."""

from __future__ import annotations

from lftid.studies.uav.outcomes import _Outcome
from lftid.studies.uav.settings import METHODS, StudySettings
from lftid.studies.uav.state import _Study
from lftid.studies.uav.table4 import _table4

CORRECT = {"th1": -2.0, "th2": -3.0, "be": 0.01}


def _study(tmp_path) -> _Study:
    # the grids only: no model, no data (Table 4 reads the outcomes it is given)
    st = _Study(out=tmp_path, settings=StudySettings(th_extra=None), quiet=True)
    st.truth = dict(CORRECT)
    st.results["other_solutions"] = []
    return st


def _line(st: _Study, outcome_of) -> list[_Outcome]:
    return [_Outcome(grid="line", aid="plain", method=mt, th=st.settings.th_factor, be=b,
                     status="converged" if outcome_of(mt, b) == "truth" else "diverged",
                     outcome=outcome_of(mt, b), steps=7, cost=1e-6, params=dict(CORRECT),
                     n_simulations=3, wall_time=0.1)
            for mt in METHODS for b in st.settings.be_line]


def test_a_table4_grid_where_every_run_diverged_draws_no_figure_and_says_so(tmp_path):
    st = _study(tmp_path)
    _table4(st, _line(st, lambda mt, b: "diverged"), dict(CORRECT))
    assert st.figures == []
    assert not any(p.suffix == ".png" for p in tmp_path.iterdir())
    report = "\n".join(st.md)
    assert "![Table 4]" not in report
    assert "Every run on this grid ended the same: D (diverged); no figure is drawn." in report


def test_a_table4_grid_with_different_outcomes_still_draws_its_figure(tmp_path):
    st = _study(tmp_path)
    _table4(st, _line(st, lambda mt, b: "truth" if b < 2.0 else "diverged"), dict(CORRECT))
    assert st.figures == ["table4_line.png"]
    assert "![Table 4](table4_line.png)" in "\n".join(st.md)
