"""Flutter of a ``[flutter]`` section: the system it describes, and its p-k or k analysis.

:func:`flutter_of_section` is what ``lftid flutter CONFIG`` runs: it builds
the mass, damping and stiffness matrices and the aerodynamics (a typical
section with Theodorsen aerodynamics, or generalized matrices from a file
with a table of ``Q(ik)``) and calls :func:`lftid.ase.pk_flutter` or
:func:`lftid.ase.k_method`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..ase import FlutterResult, TypicalSection, k_method, pk_flutter
from ..ase.tables import load_aero_table
from ..io.data import read_channels
from .sections import SectionError, check_call

__all__ = ["flutter_of_section"]


def flutter_of_section(section: Mapping[str, Any]) -> FlutterResult:
    """The flutter analysis a resolved ``[flutter]`` section asks for.

    Parameters
    ----------
    section : mapping
        The resolved section (:mod:`lftid.config`): ``method`` ("pk" or
        "k"), ``rho`` [kg/m^3], ``speeds`` [m/s] (p-k) or ``k`` (k method),
        ``options`` (keywords of the method), and one of
        ``typical_section`` (keywords of :class:`lftid.ase.TypicalSection`,
        or of its ``from_parameters``) and ``matrices`` (``file`` with the
        arrays ``M``, ``K``, optionally ``B``; ``aero_table``, ``k_key``,
        ``q_key``, ``k_axis``; ``b`` [m]).

    Returns
    -------
    FlutterResult

    Raises
    ------
    SectionError
        For values the analysis rejects (naming their key path).
    DataError
        When the matrix file cannot be read.
    """
    method = section["method"]
    fn = pk_flutter if method == "pk" else k_method
    axis = np.array(section["speeds"] if method == "pk" else section["k"])
    if "typical_section" in section:
        M, B, K, Q, b = _typical_section(section)
    else:
        M, B, K, Q, b = _matrices(section["matrices"])
    opts = dict(section.get("options") or {})
    args = (M, B, K, Q, b, section["rho"], axis) if method == "pk" \
        else (M, K, Q, b, section["rho"], axis)
    check_call(fn, "flutter.options", *args, **opts)
    try:
        return fn(*args, **opts)
    except (ValueError, np.linalg.LinAlgError) as exc:
        # The methods check their inputs with ValueError; a singular matrix is
        # a property of the system given.
        raise SectionError("flutter", str(exc)) from None


def _typical_section(section: Mapping[str, Any]) -> tuple[Any, ...]:
    key = "flutter.typical_section"
    ts = dict(section["typical_section"])
    make: Any
    if "mass" in ts or "stiffness" in ts:
        make, args = TypicalSection, ()
        kw = {k: (np.array(v) if isinstance(v, list) else v) for k, v in ts.items()}
    else:
        make, args = TypicalSection.from_parameters, (ts.pop("b"), ts.pop("a"))
        # The mass ratio needs the density to give a mass.
        kw = {**ts, "rho": section["rho"]} if "mu" in ts else ts
    check_call(make, key, *args, **kw)
    try:
        sec = make(*args, **kw)
    except ValueError as exc:
        raise SectionError(key, str(exc)) from None
    return sec.mass, sec.damping, sec.stiffness, sec.aero_matrix, sec.b


def _matrices(mt: Mapping[str, Any]) -> tuple[Any, ...]:
    key = "flutter.matrices"
    arrays = read_channels(mt["file"]).channels
    missing = [mt[k] for k in ("M", "K", "B") if k in mt and mt[k] not in arrays]
    if missing:
        raise SectionError(key, f"no array {missing[0]!r} in {mt['file']}; it holds "
                                f"{sorted(arrays)}.")
    M, K = arrays[mt["M"]], arrays[mt["K"]]
    B = arrays[mt["B"]] if "B" in mt else None
    try:
        Q = load_aero_table(mt["aero_table"], k_key=mt["k_key"], q_key=mt["q_key"],
                            k_axis=mt["k_axis"])
    except (OSError, KeyError, ValueError) as exc:
        raise SectionError(f"{key}.aero_table", str(exc)) from None
    return M, B, K, Q, mt["b"]
