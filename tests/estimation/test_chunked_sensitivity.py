"""Long records are linearised a chunk of steps at a time: the same numbers as in one piece."""

from __future__ import annotations

import numpy as np
import pytest

from lftid import Record, estimate
from lftid.cases.cubic_damper import CUBIC_DAMPER_GUESS, cubic_damper, cubic_damper_record
from lftid.cases.hfb320 import HFB320_START, HFB320_X0, hfb320_model
from lftid.estimation import propagate as propagate_module
from lftid.estimation import sensitivity
from lftid.numerics.compiled import compiled_available, use_compiled


def _hfb_record() -> Record:
    model = hfb320_model()
    from lftid import simulate

    t = np.arange(0.0, 12.0, 0.1)
    de = np.where((t > 1) & (t < 3), -0.05, np.where((t > 3) & (t < 5), 0.05, 0.0))
    rec = Record(t, np.column_stack([de, np.full_like(t, 2000.0)]),
                 inputs=list(model.input_names), interpolation="zoh")
    truth = {k: v * 1.0 for k, v in HFB320_START.items()}
    return simulate(model, truth, HFB320_X0, rec).to_record()


CASES = {
    # an explicit-loop LFT, linear input
    "cubic damper": lambda: (cubic_damper(), cubic_damper_record(n_samples=61, duration=6.0),
                             CUBIC_DAMPER_GUESS, {"estimate_x0": "all"}),
    # a state-space model on a held (zoh) input: separate step ends
    "hfb320 zoh": lambda: (hfb320_model(), _hfb_record(),
                           {k: v * 1.1 for k, v in HFB320_START.items()},
                           {"x0": HFB320_X0, "estimate_x0": "none",
                            "free": ["CLal", "Cmal", "Cmq", "CDal"]}),
}


@pytest.mark.parametrize("compiled", [True, False], ids=["numba", "numpy"])
@pytest.mark.parametrize("method", ["ql2", "th", "kogan"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_chunked_linearisation_gives_the_same_iterates(monkeypatch, case, method, compiled):
    model, rec, guess, kw = CASES[case]()
    opts = dict(method=method, aids="none", refine=2, max_steps=6, tol=1e-12, **kw)
    with use_compiled(compiled):
        whole = estimate(model, rec, guess, **opts)
        monkeypatch.setattr(sensitivity, "CHUNK_STEPS", 7)  # a record of many chunks
        chunked = estimate(model, rec, guess, **opts)
    assert rec.n_samples * 2 > 7 * 5
    assert chunked.n_steps == whole.n_steps >= 3
    for a, b in zip(whole.history, chunked.history, strict=True):
        np.testing.assert_allclose(list(b.params.values()), list(a.params.values()),
                                   rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(b.x0, a.x0, rtol=1e-10, atol=1e-14)
        assert b.cost == pytest.approx(a.cost, rel=1e-9, abs=1e-24)
    np.testing.assert_allclose(chunked.fitted[0], whole.fitted[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(chunked.covariance, whole.covariance, rtol=1e-8, atol=1e-18)


@pytest.mark.skipif(not compiled_available(), reason="the sized kernel is compiled code")
@pytest.mark.parametrize("case", sorted(CASES))
def test_long_records_kernel_compiled_for_their_sizes_gives_the_same_iterates(monkeypatch,
                                                                              case):
    """A record past SIZED_FROM steps propagates by the kernel compiled for its sizes."""
    model, rec, guess, kw = CASES[case]()
    opts = dict(method="kogan", aids="none", refine=2, max_steps=6, tol=1e-12, **kw)
    monkeypatch.setattr(sensitivity, "CHUNK_STEPS", 7)
    generic = estimate(model, rec, guess, **opts)
    calls = []
    real = propagate_module.sized_small_kernel
    monkeypatch.setattr(propagate_module, "sized_small_kernel",
                        lambda *a: calls.append(a) or real(*a))
    monkeypatch.setattr(sensitivity, "SIZED_FROM", 2 * rec.n_samples - 2)  # this record
    sized = estimate(model, rec, guess, **opts)
    assert calls and generic.n_steps == sized.n_steps >= 3
    for a, b in zip(generic.history, sized.history, strict=True):
        assert list(b.params.values()) == list(a.params.values())
    np.testing.assert_array_equal(sized.covariance, generic.covariance)
