"""The paper's numerical study (section VI) on the generic UAV: ``lftid demo``.

:func:`run_study` repeats the protocol of the paper's section VI (MATH.md
section 7) on :func:`lftid.cases.generic_uav.generic_uav` and writes a
report folder (``report.md`` with tables and PNG figures, ``results.json``):

1. responses (the paper's Figs. 4-6): pitch rate for several linear hinge
   damping coefficients, and the pitch rate and aileron rotation of the
   nonlinear (cubic) plant, which settle into a limit cycle;
2. the data (Figs. 7-8): the 0-0.05 s fragment, 101 samples, of the response
   to an actuator step of 0.1 rad from ``x0 = 0.02 x(0.01)``, ``x(t)`` the
   step response from rest;
3. Table 2: sup norms of the output sensitivities ``dy/dz0`` at the initial
   guesses (``th = 1.5 th_true``, ``be0 = 2 be_true``, ``x0 = 0``);
4. Table 3: the three sets of estimated initial conditions (none; the six
   modal states with the largest sup norms; those without the 2nd and 3rd
   of them, as the paper drops its 2nd and 3rd) and the ``"auto"`` choice;
5. Table 4: steps to convergence of QL2, tangent hyperbolas and Kogan over
   guesses of ``be`` (the paper's grid and a finer one) at
   ``th = 1.5 th_true`` and initial-condition set 3; maps of the outcome over
   a two-dimensional grid of guesses; the same with the globalization aids
   of :mod:`lftid.estimation.globalization`;
   the aids again with the data's initial state given and none estimated
   (``known_x0``): on our data IC set 3 has a solution that fits better
   than the one near the truth, so the globalization target ("reaches the truth")
   is judged where the truth is the least-squares solution;
6. Figs. 9-10: iteration histories;
7. the paper's Table 4 beside ours, and whether its conclusions hold here,
   computed from the measured numbers.

Every sweep writes its finished runs to ``out/sweeps/`` as they complete;
``run_study(..., resume=True)`` (``lftid demo --resume``) reads them back
after an interruption instead of running them again.

Outcome of a run. The "correct solution" of an initial-condition set is the
estimate reached from the true parameters (a tight Kogan run): with some
initial states fixed at zero it differs a little from the truth, as in the
paper's Table 3. A run *converged to the truth* when it converged within
``truth_rtol`` (relative, every parameter) of it; *converged elsewhere*
when it converged to anything else (those solutions are listed with their
``J/N``); otherwise it *diverged* (any other status: diverged, step limit,
stalled, singular, failed).

The two-dimensional map varies ``th1`` and ``th2`` by one common factor
(the paper's guess is ``th0 = 1.5 th_true``, one factor on the vector)
against ``be``, both log-spaced; its default range, 0.3x-3x for ``th`` and
0.3x-5x for ``be``, holds the globalization target's 0.3x-3x and the paper's be grid.

The many independent estimations run on Dask through
:func:`lftid.analysis.sweep.sweep`, on a small local cluster (two worker
processes by default: the engine is bound by the interpreter lock, so
threads would not run in parallel).

The modules, one concept each: :mod:`.paper` (the paper's published
numbers), :mod:`.settings` (:class:`StudySettings`, the aids, the
protocols), :mod:`.outcomes` (a run's outcome, the other solutions),
:mod:`.state` (what the stages share), the stages :mod:`.responses`,
:mod:`.data`, :mod:`.tables` (the model and Tables 1-3), :mod:`.sweeps`,
:mod:`.table4`, :mod:`.aids` (the aids and the maps), :mod:`.histories`,
:mod:`.verdict`; :mod:`.figures` (matplotlib only), :mod:`.report`
(Markdown and JSON) and
:mod:`.run` (:func:`run_study`, the sequence of stages).
:mod:`lftid.studies.uav.study` re-exports them as they were before the split.
"""

from .outcomes import classify
from .paper import (
    PAPER_BE_UNIT,
    PAPER_FLUTTER,
    PAPER_MEAN_SQUARE,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
)
from .run import run_study
from .settings import AIDS, FINE_CONTINUATION, LCO_INTEGRATOR, METHODS, StudySettings

__all__ = [
    "AIDS",
    "FINE_CONTINUATION",
    "LCO_INTEGRATOR",
    "METHODS",
    "PAPER_BE_UNIT",
    "PAPER_FLUTTER",
    "PAPER_MEAN_SQUARE",
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "StudySettings",
    "classify",
    "run_study",
]
