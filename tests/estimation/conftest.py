"""Test systems for the estimator: noise-free data from the high-accuracy simulator."""

from dataclasses import dataclass

import numpy as np
import pytest

from lftid import Cubic, LFTModel, Record, StateSpaceModel, SymbolicMatrix, simulate
from lftid.cases.cubic_damper import cubic_damper


@dataclass
class System:
    name: str
    model: object
    true: dict
    guess: dict
    x0: list
    data: Record


def _nonaffine_lft() -> LFTModel:
    """Natural frequency `a` and damping ratio `z` enter A, B1 and C1 non-affinely."""
    A = SymbolicMatrix([["0", "1"], ["-a**2", "-2*z*a"]], parameters=["a", "z"])
    B1 = SymbolicMatrix([["0"], ["a**2"]], parameters=["a"])
    C1 = SymbolicMatrix([["1", "0"], ["0", "1/a"]], parameters=["a"])
    return LFTModel(A, B1=B1, B2=[[0], [-1]], C1=C1, C2=[[0, 1]], nonlinearity=Cubic("be"),
                    inputs=["u"], name="non-affine LFT")


def _pendulum() -> StateSpaceModel:
    return StateSpaceModel({"th": "om", "om": "-gl*sin(th) - c*om + b*u"},
                           {"th": "th", "om": "om"}, inputs=["u"], parameters=["gl", "c", "b"],
                           name="pendulum")


def make_system(name: str, n_samples: int = 101, noise: float = 0.0, seed: int = 0) -> System:
    t = np.linspace(0.0, 10.0, n_samples)
    rec = Record(t, 2.0 * np.sin(1.3 * t))
    if name == "cubic":
        model, true, guess, x0 = cubic_damper(), {"k": 4.0, "be": 0.5}, \
            {"k": 3.0, "be": 0.8}, [0.5, 0.0]
    elif name == "nonaffine":
        model, true, guess, x0 = _nonaffine_lft(), {"a": 2.0, "z": 0.1, "be": 0.5}, \
            {"a": 1.7, "z": 0.15, "be": 0.7}, [0.5, 0.0]
    elif name == "pendulum":
        model, true, guess, x0 = _pendulum(), {"gl": 9.0, "c": 0.3, "b": 2.0}, \
            {"gl": 8.5, "c": 0.4, "b": 2.2}, [1.0, 0.0]
    else:
        raise KeyError(name)
    sim = simulate(model, true, x0, rec, rtol=1e-12, atol=1e-14)
    return System(name, model, true, guess, x0, sim.to_record(noise=noise or None, seed=seed))


@pytest.fixture(scope="session")
def systems():
    return {name: make_system(name) for name in ("cubic", "nonaffine", "pendulum")}
