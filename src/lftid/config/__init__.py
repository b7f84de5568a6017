"""Experiment configuration: one TOML file describes a model, its data and the estimation.

:func:`load_config` reads and validates a file into a :class:`Config`;
:meth:`Config.build` turns it into an :class:`Experiment` (the model, the
records and the keyword arguments of :func:`lftid.estimate` and
:func:`lftid.simulate`). Every problem of the input is a
:class:`ConfigError` naming the key path (``record[0].file``) and what is
wrong; problems inside data files are :class:`~lftid.io.data.DataError`.
The *resolved* configuration (:attr:`Experiment.config`: defaults filled
in, paths absolute) is saved with every result; loading it again (from
``config.toml`` or ``result.json``) repeats the run exactly.

The sections, in brief (``docs/cli.md`` has the full list of keys)::

    name = "my experiment"          # optional; default: the file name

    [model]                         # one of three kinds:
    case = "cubic_damper"           #   a built-in model (`benchmark = ...`, the older
    #                               #   spelling, too), with `options = {...}`
    # file = "plant.npz"            #   an LFT: [model.matrices], [model.parameters],
    #                               #   [model.nonlinearity] (inline or from `file`)
    # [model.statespace]            #   a state-space model: rhs, outputs, ...

    [[record]]                      # one table per maneuver; one of:
    file = "run1.csv"               #   a data file, `inputs`/`outputs` map channels
    # case = "cubic_damper"         #   the built-in simulated record (noise, seed)
    # signals = {F = "2*sin(t)"}    #   inputs as formulas of t, outputs simulated

    [estimate]                      # arguments of lftid.estimate
    [simulate]                      # arguments of lftid.simulate
    [sweep]                         # a grid of runs: grid = {"estimate.guess.be" = [...]}
    [identifiability]               # lftid identifiability
    [flutter]                       # lftid flutter

The package, one concept per module: :mod:`~lftid.config.schema` (the
tables as pydantic models) with :mod:`~lftid.config.fields` and
:mod:`~lftid.config.values` (the value types), :mod:`~lftid.config.errors`
(:class:`ConfigError` from a validation error), :mod:`~lftid.config.resolve`
(the sections in order), :mod:`~lftid.config.build`,
:mod:`~lftid.config.models` and :mod:`~lftid.config.records` (the
experiment), :mod:`~lftid.config.experiment`, :mod:`~lftid.config.paths`
(sweep key paths) and :mod:`~lftid.config.io` (load and dump). The
built-in models are :data:`lftid.cases.registry.CASES`.

Index conventions: matrix elements and data columns count from 0, as in
numpy (the paper's ``A(22, 8)`` is ``element = [21, 7]``).
"""

from ..cases.registry import CASES
from .errors import ConfigError
from .experiment import Experiment
from .io import Config, load_config, parse_config, to_toml
from .schema import CONFIG_VERSION, NONLINEAR_ELEMENTS

#: The built-in models by name (:data:`lftid.cases.registry.CASES`).
BENCHMARKS = CASES

__all__ = [
    "BENCHMARKS",
    "CASES",
    "CONFIG_VERSION",
    "NONLINEAR_ELEMENTS",
    "Config",
    "ConfigError",
    "Experiment",
    "load_config",
    "parse_config",
    "to_toml",
]
