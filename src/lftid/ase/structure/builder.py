"""The builder of a beam-stick finite-element model, :class:`Structure`."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from lftid.ase.modal import ModalModel, ModeShapes, structural_damping
from lftid.ase.structure.constraints import transformation
from lftid.ase.structure.elements import (
    DOF_NAMES,
    Beam,
    Hinge,
    Link,
    Mass,
    dof_indices,
    nonneg,
    vec3,
)
from lftid.ase.structure.matrices import full_matrices
from lftid.ase.structure.modes import normal_modes

__all__ = ["Structure"]


class Structure:
    """Builder of a beam-stick finite-element model.

    Add nodes, elements, masses, links, hinges, springs and boundary
    conditions, then call :meth:`modal_analysis`. With no boundary
    condition the structure is free-free.

    Examples
    --------
    >>> s = Structure()
    >>> s.add_node("root", (0, 0, 0)); s.add_node("tip", (0, 1, 0))
    >>> s.add_beam("root", "tip", EIy=1e4, EIz=1e5, GJ=5e3, EA=1e7,
    ...            mass_per_length=2.0, inertia_per_length=0.01)
    >>> s.clamp("root")
    >>> modal = s.modal_analysis(4)
    """

    def __init__(self) -> None:
        self._nodes: dict[str, np.ndarray] = {}
        self._beams: list[Beam] = []
        self._masses: list[Mass] = []
        self._links: dict[str, Link] = {}
        self._hinges: dict[str, Hinge] = {}
        self._springs: list[tuple[str, int, str | None, float]] = []
        self._fixed: set[tuple[str, int]] = set()

    # ----------------------------------------------------------- building --
    @property
    def nodes(self) -> dict[str, np.ndarray]:
        """Node name -> coordinates [m] (a copy)."""
        return {k: v.copy() for k, v in self._nodes.items()}

    @property
    def hinges(self) -> tuple[str, ...]:
        """Names of the hinge rotations."""
        return tuple(self._hinges)

    def _node(self, name: str, arg: str) -> str:
        if name not in self._nodes:
            raise ValueError(f"`{arg}`: unknown node {name!r}.")
        return name

    def add_node(self, name: str, xyz: Sequence[float]) -> str:
        """Add a node at coordinates `xyz` [m]; returns its name."""
        name = str(name)
        if name in self._nodes or name in self._hinges:
            raise ValueError(f"`name`: {name!r} is already used.")
        if "." in name:
            raise ValueError(f"`name`: node names may not contain '.'; got {name!r}.")
        self._nodes[name] = vec3(xyz, "xyz")
        return name

    def add_beam(
        self,
        n1: str,
        n2: str,
        *,
        EIy: float,
        EIz: float,
        GJ: float,
        EA: float | None = None,
        mass_per_length: float = 0.0,
        inertia_per_length: float = 0.0,
        cg_offset: Sequence[float] = (0.0, 0.0, 0.0),
        up: Sequence[float] | None = None,
    ) -> None:
        """Add a uniform 3-D beam element between nodes `n1` and `n2`.

        The element's local x runs from `n1` to `n2`; local z is `up` made
        perpendicular to it (default global z, or global x for an element
        along z), local y completes the right-handed frame.

        Parameters
        ----------
        n1, n2 : str
            End nodes (the beam axis: elastic/shear axis).
        EIy : float
            Bending stiffness about local y [N m^2]: deflection along local z.
        EIz : float
            Bending stiffness about local z [N m^2]: deflection along local y.
        GJ : float
            St-Venant torsional stiffness [N m^2].
        EA : float, optional
            Axial stiffness [N]. None: no axial stiffness (fix the axial
            degrees of freedom, or they are zero-frequency mechanisms).
        mass_per_length : float
            Mass per unit length [kg/m].
        inertia_per_length : float
            Polar mass moment of inertia per unit length about the beam axis
            [kg m] (includes the offset of the mass centre); rotary inertia
            of bending is neglected (Euler-Bernoulli).
        cg_offset : 3 floats
            Vector from the beam axis to the section's mass centre, global
            axes [m]; its component along the beam is ignored.
        up : 3 floats, optional
            Direction of local z.
        """
        self._node(n1, "n1")
        self._node(n2, "n2")
        if n1 == n2:
            raise ValueError("`n2` must differ from `n1`.")
        if np.linalg.norm(self._nodes[n2] - self._nodes[n1]) == 0.0:
            raise ValueError(f"nodes {n1!r} and {n2!r} coincide; a beam needs a length.")
        self._beams.append(
            Beam(
                n1, n2,
                None if EA is None else nonneg(EA, "EA"),
                nonneg(EIy, "EIy"), nonneg(EIz, "EIz"), nonneg(GJ, "GJ"),
                nonneg(mass_per_length, "mass_per_length"),
                nonneg(inertia_per_length, "inertia_per_length"),
                vec3(cg_offset, "cg_offset"),
                None if up is None else vec3(up, "up"),
            )
        )

    def add_mass(
        self,
        node: str,
        mass: float,
        inertia: Sequence[float] | np.ndarray | None = None,
        offset: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Add a rigid lumped mass attached to `node`.

        Parameters
        ----------
        node : str
        mass : float
            [kg].
        inertia : 3 floats or (3, 3) array, optional
            Inertia tensor about the mass's own centre, global axes [kg m^2]
            (3 floats: the diagonal).
        offset : 3 floats
            Vector from the node to the mass centre [m].
        """
        self._node(node, "node")
        J = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float)
        if J.shape == (3,):
            J = np.diag(J)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise ValueError(f"`inertia` must be 3 values or a 3x3 matrix; got shape {J.shape}.")
        if np.max(np.abs(J - J.T)) > 1e-12 * max(1.0, np.max(np.abs(J))):
            raise ValueError("`inertia` must be symmetric.")
        if np.min(np.linalg.eigvalsh(J)) < -1e-12 * max(1.0, np.max(np.abs(J))):
            raise ValueError("`inertia` must be positive semi-definite.")
        self._masses.append(Mass(node, nonneg(mass, "mass"), J, vec3(offset, "offset")))

    def _add_link(self, master: str, slave: str, hinge: str | None,
                  axis: np.ndarray | None) -> None:
        self._node(master, "master")
        self._node(slave, "slave")
        if master == slave:
            raise ValueError("`slave` must differ from `master`.")
        if slave in self._links:
            raise ValueError(f"`slave`: node {slave!r} is already the slave of a link.")
        if any(n == slave for n, _ in self._fixed):
            raise ValueError(f"`slave`: node {slave!r} has fixed degrees of freedom.")
        self._links[slave] = Link(master, slave, hinge, axis)

    def add_rigid_link(self, master: str, slave: str) -> None:
        """Make `slave` move rigidly with `master` (``u_s = u_m + r_m x (x_s - x_m)``)."""
        self._add_link(master, slave, None, None)

    def add_hinge(
        self,
        master: str,
        slave: str,
        axis: Sequence[float],
        *,
        name: str,
        stiffness: float | None = None,
    ) -> None:
        """Link `slave` to `master` with the rotation about `axis` released.

        ``u_s = u_m + r_m x (x_s - x_m)``, ``r_s = r_m + phi * axis`` with
        ``phi`` the hinge rotation [rad], a degree of freedom named `name`
        (positive right-handed about `axis`). Links that give the same
        `name` share one ``phi``: a control surface on several hinges.

        Parameters
        ----------
        master, slave : str
            Nodes; `slave` must not be linked or fixed otherwise.
        axis : 3 floats
            Hinge axis direction (normalised here).
        name : str
            Hinge name; also its point name in the mode shapes.
        stiffness : float, optional
            Rotational spring on ``phi`` [N m/rad]. Give it once per hinge
            name. None or 0: no spring (a control surface driven rigidly by
            its actuator, or a free hinge).
        """
        name = str(name)
        ax = vec3(axis, "axis")
        if np.linalg.norm(ax) == 0:
            raise ValueError("`axis` must be non-zero.")
        ax = ax / np.linalg.norm(ax)
        if name in self._nodes:
            raise ValueError(f"`name`: {name!r} is already a node name.")
        h = self._hinges.get(name)
        if h is None:
            k_h = None if stiffness is None else nonneg(stiffness, "stiffness")
            self._hinges[name] = Hinge(name, k_h)
        elif stiffness is not None:
            if h.stiffness is not None:
                raise ValueError(f"`stiffness` of hinge {name!r} was already given.")
            h.stiffness = nonneg(stiffness, "stiffness")
        self._add_link(master, slave, name, ax)

    def add_spring(
        self, node: str, dof: str, stiffness: float, *, other: str | None = None
    ) -> None:
        """Add a spring on degree of freedom `dof` of `node`.

        Grounded, or between the same `dof` of `node` and `other`
        (``k (q_node - q_other)^2 / 2``). Units [N/m] or [N m/rad].
        """
        self._node(node, "node")
        if other is not None:
            self._node(other, "other")
        (d,) = dof_indices([dof])
        self._springs.append((node, d, other, nonneg(stiffness, "stiffness")))

    def fix(self, node: str, dofs: str | Iterable[str] = "all") -> None:
        """Fix degrees of freedom of `node` (``"all"``, one name, or several)."""
        self._node(node, "node")
        if node in self._links:
            raise ValueError(f"`node`: {node!r} is the slave of a link; fix its master instead.")
        for d in dof_indices(dofs):
            self._fixed.add((node, d))

    def clamp(self, node: str) -> None:
        """Fix all six degrees of freedom of `node`."""
        self.fix(node, "all")

    def symmetry(self, node: str, plane: str = "xz", kind: str = "symmetric") -> None:
        """Boundary condition of a node on a symmetry plane.

        Parameters
        ----------
        node : str
        plane : {"xz", "xy", "yz"}
            The plane, e.g. ``"xz"`` (``y = 0``) for the centre line of an
            aircraft with y along the span.
        kind : {"symmetric", "antisymmetric"}
            Symmetric motion fixes the translation normal to the plane and
            the two in-plane rotations; antisymmetric motion the two in-plane
            translations and the rotation about the normal.
        """
        normals = {"yz": 0, "xz": 1, "xy": 2}
        if plane not in normals:
            raise ValueError(f"`plane` must be one of {sorted(normals)}; got {plane!r}.")
        if kind not in ("symmetric", "antisymmetric"):
            raise ValueError(f"`kind` must be 'symmetric' or 'antisymmetric'; got {kind!r}.")
        nrm = normals[plane]
        others = [i for i in range(3) if i != nrm]
        if kind == "symmetric":
            idx = [nrm, *(3 + i for i in others)]
        else:
            idx = [*others, 3 + nrm]
        self.fix(node, [DOF_NAMES[i] for i in idx])

    # ----------------------------------------------------------- assembly --
    def _full_dof_names(self) -> list[str]:
        names = [f"{n}.{d}" for n in self._nodes for d in DOF_NAMES]
        return names + list(self._hinges)


    def _assemble_full(self) -> tuple[np.ndarray, np.ndarray]:
        return full_matrices(self._nodes, self._beams, self._masses, self._springs, self._hinges)

    def _transformation(self) -> tuple[np.ndarray, list[int]]:
        """``q_full = T q_indep`` and the full indices of the independent dofs."""
        return transformation(self._nodes, self._links, self._hinges)

    def assemble(
        self, *, fixed_hinges: Iterable[str] = ()
    ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """Stiffness and mass on the free independent degrees of freedom.

        Parameters
        ----------
        fixed_hinges : iterable of str
            Hinges whose rotation is held at zero.

        Returns
        -------
        K, M : ndarray, shape (nd, nd)
        dof_names : tuple of str, length nd
            ``"<node>.<dof>"`` or hinge names.
        """
        K, M, _, _, names = self._reduced(tuple(fixed_hinges))
        return K, M, names

    def _reduced(self, fixed_hinges: tuple[str, ...]):
        if not self._nodes:
            raise ValueError("the structure has no nodes.")
        for h in fixed_hinges:
            if h not in self._hinges:
                raise ValueError(f"`controls`/`fixed_hinges`: unknown hinge {h!r}.")
        Kf, Mf = self._assemble_full()
        T, indep = self._transformation()
        node_ix = {n: i for i, n in enumerate(self._nodes)}
        nn = len(self._nodes)
        fixed = {6 * node_ix[n] + d for n, d in self._fixed}
        fixed |= {6 * nn + list(self._hinges).index(h) for h in fixed_hinges}
        active = [c for c, f in enumerate(indep) if f not in fixed]
        Ta = T[:, active]
        names = self._full_dof_names()
        return Ta.T @ Kf @ Ta, Ta.T @ Mf @ Ta, Ta, active, tuple(names[indep[c]] for c in active)

    # ------------------------------------------------------------- modes --
    def modal_analysis(
        self,
        n_modes: int,
        *,
        controls: Sequence[str] = (),
        g: float | Sequence[float] | None = None,
        points: Sequence[str] | None = None,
    ) -> ModalModel:
        """Normal modes, control modes and mode shapes.

        Solves ``K phi = omega^2 M phi`` (``scipy.linalg.eigh``) on the free
        degrees of freedom; degrees of freedom without mass are condensed
        statically first (exact for them). Modes are mass-normalised, so
        ``Mhh = I`` and ``Khh = diag(omega^2)``; each is signed so that its
        largest component is positive.

        Control modes: for each hinge in `controls`, a unit rotation of that
        hinge with all independent degrees of freedom at rest. A control
        hinge without a spring is driven rigidly by its actuator and held at
        zero in the normal modes; one with a spring (the actuator's
        stiffness) keeps its rotation in the normal modes and the control
        mode adds the commanded deflection. ``Mhc = Phi^T M Phi_c``.

        Parameters
        ----------
        n_modes : int
            Number of lowest modes to keep.
        controls : sequence of str
            Hinge names that are control surfaces.
        g : float or sequence, optional
            Structural damping per mode (see
            :func:`~lftid.ase.modal.structural_damping`:
            ``Bhh = diag(g omega_j)`` here); zero damping if omitted.
        points : sequence of str, optional
            Point names to keep in the mode shapes (``"<node>.<dof>"`` or
            hinge names); all if omitted.

        Returns
        -------
        ModalModel
            Modes named ``mode1 ..``; control modes named after their hinges.

        Raises
        ------
        ValueError
            For a bad `n_modes`, unknown hinges or points, or degrees of
            freedom with neither mass nor stiffness.
        """
        controls = tuple(str(c) for c in controls)
        if len(set(controls)) != len(controls):
            raise ValueError("`controls` repeats a hinge.")
        rigid = tuple(c for c in controls if c in self._hinges and not self._hinges[c].stiffness)
        K, M, Ta, _, names = self._reduced(rigid)
        lam, full = normal_modes(K, M, Ta, names, n_modes)
        # Control modes live in the full space: the hinge column of T carries
        # the rotation to every node hinged on it.
        T, indep = self._transformation()
        nn = len(self._nodes)
        Ec = np.zeros((full.shape[0], len(controls)))
        for j, cname in enumerate(controls):
            if cname not in self._hinges:
                raise ValueError(f"`controls`: unknown hinge {cname!r}.")
            fidx = 6 * nn + list(self._hinges).index(cname)
            Ec[:, j] = T[:, indep.index(fidx)]
        _, Mf = self._assemble_full()
        Mhc = full.T @ Mf @ Ec
        all_names = self._full_dof_names()
        if points is None:
            keep = list(range(len(all_names)))
        else:
            ix = {nm: i for i, nm in enumerate(all_names)}
            missing = [p for p in points if p not in ix]
            if missing:
                raise ValueError(f"`points`: unknown point names {missing}.")
            keep = [ix[p] for p in points]
        shapes = ModeShapes(tuple(all_names[i] for i in keep), full[keep], Ec[keep])
        Mhh = np.eye(n_modes)
        Khh = np.diag(lam)
        Bhh = None if g is None else structural_damping(Mhh, Khh, g)
        return ModalModel(
            Mhh=Mhh,
            Khh=Khh,
            Bhh=Bhh,
            Mhc=Mhc,
            mode_names=[f"mode{i + 1}" for i in range(n_modes)],
            control_names=controls,
            points=shapes,
        )
