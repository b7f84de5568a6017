"""The beam-stick structure of the half UAV (:class:`UAVStructure`) and its builder."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lftid.ase.aero import Strip
from lftid.ase.structure import Structure

from .design import UAVDesign, _design


class UAVStructure(Structure):
    """The beam-stick model of :class:`UAVDesign` (a :class:`~lftid.ase.structure.Structure`).

    Node names: fuselage ``f0 .. f11`` (``f4`` is under the wing's elastic
    axis), wing ``w0 .. w16`` on the elastic axis (``w0``, the root, on the
    plane of symmetry ``wing_height`` above ``f4``, rigidly linked to it),
    aileron ``a<i>``
    on the hinge line next to wing node ``w<i>``, tail ``t1 .. t4``
    (``t0`` is the fuselage node at the tail's elastic axis), elevator
    ``e0 .. e4``. Hinges ``"aileron"`` (the control surface; spring in the
    inboard hinge ``a<i0>``) and ``"elevator"``.

    Attributes
    ----------
    design : UAVDesign
    fuselage_nodes, wing_nodes, aileron_nodes, tail_nodes, elevator_nodes : tuple of str
        ``wing_nodes[0]`` is the wing root ``w0`` (a slave of the rigid link
        to the fuselage), ``tail_nodes[0]`` a fuselage node (the tail's root).
    wing_stations, tail_stations : ndarray
        Spanwise positions of the wing and tail nodes [m].
    actuator_hinge : (str, str)
        ``(aileron node, wing node)`` of the hinge with the actuator spring:
        the two points of the nonlinear damper (eq. 46).
    sensor_node : str
        Fuselage node of the pitch-rate sensor (the one nearest the centre
        of gravity).
    """

    def __init__(self, design: UAVDesign | None = None) -> None:
        super().__init__()
        d = UAVDesign() if design is None else design
        self.design = d
        self._check(d)
        # Fuselage on the plane of symmetry: symmetric motion keeps uy, rx, rz at 0.
        xs = d.fuselage_stations
        fus = tuple(self.add_node(f"f{i}", (x, 0.0, 0.0)) for i, x in enumerate(xs))
        for n in fus:
            self.symmetry(n, "xz", "symmetric")
        for i in range(len(xs) - 1):
            front = xs[i + 1] <= d.wing_x + 1e-9
            EI = d.fuselage_EI_front if front else d.fuselage_EI_rear
            # Lateral bending and torsion are antisymmetric (fixed by the
            # symmetry plane); their stiffnesses only have to be non-zero.
            self.add_beam(fus[i], fus[i + 1], EIy=EI, EIz=EI, GJ=EI, EA=d.fuselage_EA,
                          mass_per_length=d.fuselage_mass_per_length)
        for _, x, m in d.fuselage_masses:
            self.add_mass(fus[self._station(xs, x, "fuselage_masses")], m)
        self.fuselage_nodes = fus
        # Wing on its elastic axis, a height `wing_height` above the fuselage
        # beam (a high wing): its root node `w0` rides on a rigid link from
        # the fuselage node below it. The offset is what couples the wing's
        # fore-and-aft bending into the fuselage's pitch (a fore-aft shear
        # at the root acts `wing_height` above the fuselage's axis).
        ys = np.linspace(0.0, d.semispan, d.wing_elements + 1)
        zw = d.wing_height
        root_f = fus[self._station(xs, d.wing_x, "wing_x")]
        root = self.add_node("w0", (d.wing_x, 0.0, zw))
        self.add_rigid_link(root_f, root)
        wing = [root] + [self.add_node(f"w{i}", (d.wing_x, y, zw)) for i, y in
                         enumerate(ys[1:], start=1)]
        for i in range(d.wing_elements):
            inner = ys[i + 1] <= d.wing_break + 1e-9
            pre = "inner_" if inner else "outer_"
            m = getattr(d, pre + "mass_per_length")
            self.add_beam(
                wing[i], wing[i + 1], EIy=getattr(d, pre + "EI"),
                EIz=getattr(d, pre + "EI_chordwise"), GJ=getattr(d, pre + "GJ"), EA=d.wing_EA,
                mass_per_length=m, inertia_per_length=m * d.wing_radius_of_gyration**2,
                cg_offset=(getattr(d, pre + "cg_offset"), 0.0, 0.0),
            )
        if d.tip_pod_mass > 0:
            self.add_mass(wing[-1], d.tip_pod_mass, inertia=(d.tip_pod_inertia,) * 3)
        self.wing_nodes = tuple(wing)
        self.wing_stations = ys
        # Aileron: one rotation shared by all its hinge points (rigid in
        # torsion); the actuator spring sits in the inboard hinge.
        y1, y2 = d.aileron_span
        on = [i for i, y in enumerate(ys) if y1 - 1e-9 <= y <= y2 + 1e-9]
        x_h = d.wing_le_x + d.aileron_hinge * d.chord
        I_cg = d.aileron_mass_per_length * d.aileron_radius_of_gyration**2
        ail = []
        for k, i in enumerate(on):
            w = self._tributary(ys, on, k)
            a = self.add_node(f"a{i}", (x_h, ys[i], zw))
            self.add_hinge(wing[i], a, (0.0, 1.0, 0.0), name="aileron",
                           stiffness=d.actuator_stiffness if k == 0 else None)
            self.add_mass(a, d.aileron_mass_per_length * w, inertia=(0.0, I_cg * w, 0.0),
                          offset=(d.aileron_cg_offset, 0.0, 0.0))
            ail.append(a)
        self.aileron_nodes = tuple(ail)
        self.actuator_hinge = (ail[0], wing[on[0]])
        self._aileron_wing_index = tuple(on)
        # Horizontal tail rooted at the fuselage node on its elastic axis,
        # elevator over its whole span, held by a stiff actuator.
        yt = np.linspace(0.0, d.tail_semispan, d.tail_elements + 1)
        troot = fus[self._station(xs, d.tail_x, "tail_x")]
        tail = [troot] + [self.add_node(f"t{i}", (d.tail_x, y, 0.0)) for i, y in
                          enumerate(yt[1:], start=1)]
        mt = d.tail_mass_per_length
        for i in range(d.tail_elements):
            self.add_beam(tail[i], tail[i + 1], EIy=d.tail_EI, EIz=d.tail_EI_chordwise,
                          GJ=d.tail_GJ, EA=d.wing_EA, mass_per_length=mt,
                          inertia_per_length=mt * d.tail_radius_of_gyration**2)
        x_e = d.tail_le_x + d.elevator_hinge * d.tail_chord
        me = d.elevator_mass_per_length
        elev = []
        idx = list(range(len(yt)))
        for k, i in enumerate(idx):
            w = self._tributary(yt, idx, k)
            e = self.add_node(f"e{i}", (x_e, yt[i], 0.0))
            self.add_hinge(tail[i], e, (0.0, 1.0, 0.0), name="elevator",
                           stiffness=d.elevator_stiffness if k == 0 else None)
            self.add_mass(e, me * w, inertia=(0.0, me * d.elevator_radius_of_gyration**2 * w, 0.0),
                          offset=(d.elevator_cg_offset, 0.0, 0.0))
            elev.append(e)
        self.tail_nodes = tuple(tail)
        self.elevator_nodes = tuple(elev)
        self.tail_stations = yt
        self.sensor_node = fus[int(np.argmin(np.abs(np.asarray(xs) - self.mass_properties()[1])))]

    # -------------------------------------------------------------- helpers --
    @staticmethod
    def _check(d: UAVDesign) -> None:
        y1, y2 = d.aileron_span
        if not 0.0 <= y1 < y2 <= d.semispan:
            raise ValueError(
                f"`aileron_span` must lie within the half-span; got {d.aileron_span}."
            )
        if not d.wing_elastic_axis < d.aileron_hinge < 1.0:
            raise ValueError("`aileron_hinge` must lie between the elastic axis and the trailing "
                             f"edge; got {d.aileron_hinge}.")
        if not d.tail_elastic_axis < d.elevator_hinge < 1.0:
            raise ValueError("`elevator_hinge` must lie between the tail's elastic axis and its "
                             f"trailing edge; got {d.elevator_hinge}.")
        dy = d.semispan / d.wing_elements
        for y in (y1, y2, d.wing_break):
            if abs(y / dy - round(y / dy)) > 1e-9:
                raise ValueError(
                    f"the aileron edges and the wing break must fall on wing nodes (every {dy:g} "
                    f"m); got {y}."
                )

    @staticmethod
    def _station(xs: Sequence[float], x: float, what: str) -> int:
        i = int(np.argmin(np.abs(np.asarray(xs) - x)))
        if abs(xs[i] - x) > 1e-6:
            raise ValueError(f"`{what}`: x = {x} is not a fuselage station {tuple(xs)}.")
        return i

    @staticmethod
    def _tributary(y: np.ndarray, idx: Sequence[int], k: int) -> float:
        """Span carried by node ``idx[k]`` of a run of consecutive nodes [m]."""
        lo = y[idx[k - 1]] if k > 0 else y[idx[0]]
        hi = y[idx[k + 1]] if k + 1 < len(idx) else y[idx[-1]]
        return 0.5 * (hi - lo)

    def mass_properties(self) -> tuple[float, float]:
        """Total mass [kg] and x of the centre of gravity [m], from the design.

        Exact for the model (consistent beam masses with their offsets,
        lumped masses with theirs); :func:`uav_mass_properties` gets the same
        numbers from the rigid-body modes.
        """
        d = self.design
        parts = [(m, x) for _, x, m in d.fuselage_masses]
        xs = d.fuselage_stations
        parts.append((d.fuselage_mass_per_length * (xs[-1] - xs[0]), 0.5 * (xs[0] + xs[-1])))
        wb, s = d.wing_break, d.semispan
        parts.append((d.inner_mass_per_length * wb, d.wing_x + d.inner_cg_offset))
        parts.append((d.outer_mass_per_length * (s - wb), d.wing_x + d.outer_cg_offset))
        parts.append((d.tip_pod_mass, d.wing_x))
        y1, y2 = d.aileron_span
        parts.append((d.aileron_mass_per_length * (y2 - y1),
                      d.wing_le_x + d.aileron_hinge * d.chord + d.aileron_cg_offset))
        parts.append((d.tail_mass_per_length * d.tail_semispan, d.tail_x))
        parts.append((d.elevator_mass_per_length * d.tail_semispan,
                      d.tail_le_x + d.elevator_hinge * d.tail_chord + d.elevator_cg_offset))
        m = np.array(parts)
        total = float(m[:, 0].sum())
        return total, float(m[:, 0] @ m[:, 1] / total)

    # ------------------------------------------------------------ aerodynamics --
    def strips(self) -> tuple[Strip, ...]:
        """Aerodynamic strips of the wing and the tail (half an element each side of a node).

        A wing node at an aileron edge gets two strips, one with and one
        without the aileron. Motion read at the elastic axes: ``h = -uz``,
        ``alpha = ry``, flap ``beta`` = the hinge rotation (trailing edge
        down); the tail strips carry the elevator.
        """
        d = self.design
        out = []
        a_w = 2.0 * d.wing_elastic_axis - 1.0
        c_w = 2.0 * d.aileron_hinge - 1.0
        y1, y2 = d.aileron_span
        acc: dict[tuple[int, bool], float] = {}
        ys = self.wing_stations
        for i in range(ys.size - 1):
            lo, hi = ys[i], ys[i + 1]
            flapped = lo >= y1 - 1e-9 and hi <= y2 + 1e-9
            for node in (i, i + 1):
                acc[(node, flapped)] = acc.get((node, flapped), 0.0) + 0.5 * (hi - lo)
        for (node, flapped), w in sorted(acc.items()):
            n = self.wing_nodes[node]
            out.append(Strip(width=w, b=d.b, a=a_w, plunge=f"{n}.uz", pitch=f"{n}.ry",
                             flap="aileron" if flapped else None, c=c_w if flapped else None))
        a_t = 2.0 * d.tail_elastic_axis - 1.0
        c_t = 2.0 * d.elevator_hinge - 1.0
        yt = self.tail_stations
        idx = list(range(yt.size))
        for k, n in enumerate(self.tail_nodes):
            out.append(Strip(width=self._tributary(yt, idx, k), b=0.5 * d.tail_chord, a=a_t,
                             plunge=f"{n}.uz", pitch=f"{n}.ry", flap="elevator", c=c_t))
        return tuple(out)

    # ---------------------------------------------------------------- tables --
    def node_table(self) -> list[dict[str, Any]]:
        """Nodes with their component and coordinates (for the documentation)."""
        comp = {}
        for group, names in (("fuselage", self.fuselage_nodes), ("wing", self.wing_nodes),
                             ("aileron", self.aileron_nodes), ("tail", self.tail_nodes[1:]),
                             ("elevator", self.elevator_nodes)):
            for n in names:
                comp[n] = group
        return [{"node": n, "component": comp[n], "x": float(p[0]), "y": float(p[1]),
                 "z": float(p[2])} for n, p in self.nodes.items()]


def uav_structure(design: UAVDesign | None = None) -> UAVStructure:
    """The beam-stick model of the half UAV.

    Parameters
    ----------
    design : UAVDesign, optional
        Default: the tuned design of this module.

    Returns
    -------
    UAVStructure
    """
    return UAVStructure(_design(design))

