"""A clamped uniform straight wing with an optional hinged flap, :class:`BeamWing`."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from lftid.ase.aero import Strip, StripTheory
from lftid.ase.modal import ModalModel
from lftid.ase.structure.builder import Structure
from lftid.ase.structure.elements import nonneg

__all__ = ["BeamWing"]


class BeamWing(Structure):
    """Clamped uniform straight wing on a beam along its elastic axis.

    Axes: x aft (leading edge at ``x = 0``), y along the span from the root
    (``y = 0``, clamped) to the tip, z up. Nodes ``n0 .. nN`` lie on the
    elastic axis; their ``uz`` is the bending deflection and ``ry`` the
    nose-up twist. An optional trailing-edge flap is a rigid surface hinged
    on the line ``x = hinge * chord``, following the wing's local motion,
    with one rotation ``"flap"`` (trailing edge down) shared by all its
    sections; it is a control surface (control mode ``"flap"``).

    Parameters
    ----------
    semispan, chord : float
        [m].
    elastic_axis, cg : float
        Positions of the elastic axis and of the section's mass centre as
        fractions of the chord from the leading edge.
    mass_per_length : float
        [kg/m] (of the wing; a flap's mass is added to it).
    inertia_per_length : float
        Pitch inertia per unit length about the elastic axis [kg m].
    EI : float
        Out-of-plane (flapwise) bending stiffness [N m^2].
    GJ : float
        Torsional stiffness [N m^2].
    n_elements : int
        Number of beam elements (more where the flap edges need them).
    EI_chordwise : float, optional
        In-plane bending stiffness [N m^2]; None: in-plane motion is not
        modelled (``ux, rz`` fixed).
    EA : float, optional
        Axial stiffness [N]; None: ``uy`` fixed.
    flap : (float, float), optional
        Spanwise extent ``(y_start, y_end)`` of the flap [m].
    hinge : float, optional
        Hinge line as a fraction of the chord from the leading edge
        (required with `flap`).
    flap_mass_per_length : float
        Flap mass per unit span [kg/m].
    flap_inertia_per_length : float
        Flap inertia per unit span about its hinge line [kg m].
    flap_cg : float, optional
        Flap mass centre as a chord fraction (default: on the hinge line).
    hinge_stiffness : float, optional
        Rotational spring of the flap on its hinge, total [N m/rad]
        (actuator stiffness); None: the actuator drives the flap rigidly.

    Attributes
    ----------
    b : float
        Semichord [m], the reference semichord of :meth:`aerodynamics`.
    a : float
        Elastic axis in semichords aft of mid-chord, ``2 elastic_axis - 1``.
    stations : ndarray
        Spanwise positions of the nodes [m].
    """

    def __init__(
        self,
        semispan: float,
        chord: float,
        elastic_axis: float,
        cg: float,
        mass_per_length: float,
        inertia_per_length: float,
        EI: float,
        GJ: float,
        n_elements: int = 20,
        *,
        EI_chordwise: float | None = None,
        EA: float | None = None,
        flap: tuple[float, float] | None = None,
        hinge: float | None = None,
        flap_mass_per_length: float = 0.0,
        flap_inertia_per_length: float = 0.0,
        flap_cg: float | None = None,
        hinge_stiffness: float | None = None,
    ) -> None:
        super().__init__()
        for nm, v in (("semispan", semispan), ("chord", chord), ("EI", EI), ("GJ", GJ)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"`{nm}` must be positive; got {v}.")
        for nm, v in (("elastic_axis", elastic_axis), ("cg", cg)):
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"`{nm}` is a chord fraction in [0, 1]; got {v}.")
        if not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
            raise ValueError(f"`n_elements` must be a positive integer; got {n_elements!r}.")
        self.semispan = float(semispan)
        self.chord = float(chord)
        self.elastic_axis = float(elastic_axis)
        self.b = 0.5 * self.chord
        self.a = 2.0 * self.elastic_axis - 1.0
        self.flap = None if flap is None else (float(flap[0]), float(flap[1]))
        if self.flap is not None:
            y1, y2 = self.flap
            if not 0.0 <= y1 < y2 <= self.semispan:
                raise ValueError(
                    f"`flap` must satisfy 0 <= y_start < y_end <= semispan; got {flap}."
                )
            if hinge is None or not elastic_axis < hinge < 1.0:
                raise ValueError(
                    f"`hinge` must be a chord fraction aft of the elastic axis and before the "
                    f"trailing edge; got {hinge}."
                )
            self.hinge = float(hinge)
            cuts = sorted({0.0, y1, y2, self.semispan})
            stations = [0.0]
            for lo, hi in itertools.pairwise(cuts):
                ne = max(1, round(n_elements * (hi - lo) / self.semispan))
                stations.extend(np.linspace(lo, hi, ne + 1)[1:])
            self.stations = np.array(stations)
        else:
            if hinge is not None:
                raise ValueError("`hinge` needs `flap`.")
            self.hinge = None
            self.stations = np.linspace(0.0, self.semispan, n_elements + 1)
        x_ea = self.elastic_axis * self.chord
        for i, y in enumerate(self.stations):
            self.add_node(f"n{i}", (x_ea, y, 0.0))
        EIc = EI if EI_chordwise is None else EI_chordwise
        for i in range(len(self.stations) - 1):
            self.add_beam(
                f"n{i}", f"n{i + 1}",
                EIy=EI, EIz=EIc, GJ=GJ, EA=EA,
                mass_per_length=mass_per_length,
                inertia_per_length=inertia_per_length,
                cg_offset=((cg - elastic_axis) * self.chord, 0.0, 0.0),
            )
        self.clamp("n0")
        for i in range(1, len(self.stations)):
            if EI_chordwise is None:
                self.fix(f"n{i}", ["ux", "rz"])
            if EA is None:
                self.fix(f"n{i}", "uy")
        if self.flap is not None:
            self._add_flap(flap_mass_per_length, flap_inertia_per_length, flap_cg, hinge_stiffness)

    def _flap_widths(self) -> np.ndarray:
        """Tributary flap span of each node [m]."""
        y = self.stations
        y1, y2 = self.flap
        w = np.zeros(y.size)
        for i in range(y.size - 1):
            lo, hi = y[i], y[i + 1]
            if lo >= y1 - 1e-12 and hi <= y2 + 1e-12:
                w[i] += 0.5 * (hi - lo)
                w[i + 1] += 0.5 * (hi - lo)
        return w

    def _add_flap(self, m_f, I_f, flap_cg, k_h) -> None:
        m_f = nonneg(m_f, "flap_mass_per_length")
        I_f = nonneg(I_f, "flap_inertia_per_length")
        xcg = self.hinge if flap_cg is None else float(flap_cg)
        if not self.hinge <= xcg <= 1.0:
            raise ValueError(
                f"`flap_cg` must lie between the hinge and the trailing edge; got {xcg}."
            )
        d = (xcg - self.hinge) * self.chord
        I_cg = I_f - m_f * d * d
        if I_cg < -1e-12 * max(1.0, I_f):
            raise ValueError(
                "`flap_inertia_per_length` is less than the flap mass times the squared distance "
                "from the hinge to its mass centre."
            )
        widths = self._flap_widths()
        x_h = self.hinge * self.chord
        first = True
        for i, w in enumerate(widths):
            if w <= 0:
                continue
            f = self.add_node(f"f{i}", (x_h, self.stations[i], 0.0))
            self.add_hinge(
                f"n{i}", f, (0.0, 1.0, 0.0), name="flap", stiffness=k_h if first else None
            )
            first = False
            self.add_mass(f, m_f * w, inertia=(0.0, max(I_cg, 0.0) * w, 0.0), offset=(d, 0.0, 0.0))

    def modal_analysis(
        self,
        n_modes: int,
        *,
        controls: Sequence[str] | None = None,
        g: float | Sequence[float] | None = None,
        points: Sequence[str] | None = None,
    ) -> ModalModel:
        """As :meth:`Structure.modal_analysis`; `controls` defaults to the flap, if any."""
        if controls is None:
            controls = ("flap",) if self.flap is not None else ()
        return super().modal_analysis(n_modes, controls=controls, g=g, points=points)

    def strips(self) -> list[Strip]:
        """Aerodynamic strips: half an element on each side of every node.

        A node at a flap edge gets two strips, one with and one without the
        flap. Strip motion: ``h = -uz``, ``alpha = ry`` at the node,
        ``beta = flap``.
        """
        y = self.stations
        c = None if self.flap is None else 2.0 * self.hinge - 1.0
        acc: dict[tuple[int, bool], float] = {}
        for i in range(y.size - 1):
            lo, hi = y[i], y[i + 1]
            flapped = (
                self.flap is not None
                and lo >= self.flap[0] - 1e-12
                and hi <= self.flap[1] + 1e-12
            )
            for node in (i, i + 1):
                acc[(node, flapped)] = acc.get((node, flapped), 0.0) + 0.5 * (hi - lo)
        out = []
        for (node, flapped), w in sorted(acc.items()):
            out.append(
                Strip(
                    width=w, b=self.b, a=self.a,
                    plunge=f"n{node}.uz", pitch=f"n{node}.ry",
                    flap="flap" if flapped else None, c=c if flapped else None,
                )
            )
        return out

    def aerodynamics(self, modal: ModalModel, b_ref: float | None = None) -> StripTheory:
        """Strip theory with Theodorsen's loads over this wing's modes.

        Parameters
        ----------
        modal : ModalModel
            From :meth:`modal_analysis` (its points must include the node
            rows ``n<i>.uz``, ``n<i>.ry`` and ``flap``).
        b_ref : float, optional
            Reference semichord [m]; default the wing's semichord.
        """
        return StripTheory(modal, tuple(self.strips()), self.b if b_ref is None else b_ref)
