"""The structure of a robot: index maps, coordinate sets and springs, as one frozen record.

The paper's coordinates are ``x = [qa; qd; p]`` (Sec. 3.1.1); Pinocchio orders its
joints as the URDF lists them (leg 1, leg 2, then, when the end-effector P has tree
coordinates of its own, those: R-Min's preload bar ``q4, rho``). The solvers work in
*tree order* ``x_tree = [leg coordinates; p]``: the leg joints in Pinocchio's order,
then ``p``, so that every block of the KKT system (4) is a slice. :class:`TreeLayout`
is the one structure object every layer reads (``robot.layout``), built once per robot
from the Pinocchio model and the closure sidecar the family generator wrote
(:func:`rmin_pin.robots.urdf.closure_sidecar`): the permutations between the two
orders, where the closures act in the tree (tip joints, their offsets, the joints
supporting them), the index sets of the actuated, passive, generalised and dependent
coordinates, the springs and the dynamics' seeds. Nothing below the family generators
asks which family a robot comes from: they read these sets.

For a two-leg robot with ``k`` joints per leg, two actuated joints and the four closure
rows of Eq. (1) (``tip_i = p``), the motion left once ``qa`` is fixed has
``n - 4 - 2 = 2 (k - 2)`` degrees: ``qu``, the first ``k - 2`` passive joints of each
leg (Eqs. 17-19: ``qg = [qa; qu]``); the other passive joints and ``p`` are the
dependent ``qc`` solved by the closure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from rmin_pin.core.geometry import polar_coordinates
from rmin_pin.errors import ModelError

__all__ = ["CLOSURE_ROWS", "LinearSpring", "TorsionSpring", "TreeLayout"]

#: Rows of the closure equations (1): ``phi = [tip_1 - p; tip_2 - p]`` in (x, z).
CLOSURE_ROWS = 4


class LinearSpring(NamedTuple):
    """A linear spring along a prismatic joint ``q`` whose length is ``rod_length - q``
    (R-Min's preload bar: the spring between the sleeve and the end of the rod, Eq. A7).

    Its generalised force on ``q`` is ``kt (rod_length - q - free_length)`` and its
    energy ``kt (rod_length - q - free_length)^2 / 2``.
    """

    kt: float  #: stiffness of the set [N/m]
    rod_length: float  #: l4 [m]
    free_length: float  #: l0 [m]
    joint: str = "rho"  #: the prismatic joint
    tree_index: int = -1  #: its tree index

    def tension(self, q):
        """``kt (l4 - q - l0) = -dUs/dq`` [N]: the generalised force on the joint."""
        return self.kt * (self.rod_length - q - self.free_length)

    def energy(self, q):
        """``Us = kt (l4 - q - l0)^2 / 2`` [J] (Eq. A7)."""
        return 0.5 * self.kt * (self.rod_length - q - self.free_length) ** 2


class TorsionSpring(NamedTuple):
    """A torsion spring on a revolute joint ``q``: energy ``k (q - rest)^2 / 2``."""

    stiffness: float  #: [N m/rad]
    rest: float  #: rest angle [rad]
    joint: str  #: the revolute joint
    tree_index: int = -1  #: its tree index

    def tension(self, q):
        """``-k (q - rest) = -dU/dq`` [N m]: the generalised force on the joint."""
        return -self.stiffness * (q - self.rest)

    def energy(self, q):
        """``k (q - rest)^2 / 2`` [J]."""
        return 0.5 * self.stiffness * (q - self.rest) ** 2


def _frozen(a) -> np.ndarray:
    """A read-only copy of ``a`` (the record is frozen, so are its arrays)."""
    out = np.array(a)
    out.flags.writeable = False
    return out


def _no_tree_coordinates(px: float, pz: float) -> tuple[float, ...]:
    """No tree coordinate of ``p``: P is a leg tip."""
    return ()


@dataclass(frozen=True, eq=False)
class TreeLayout:
    """The structure of a robot (built by :meth:`from_model`; ``robot.layout``).

    Attributes
    ----------
    coordinate_names : tuple of str
        Tree coordinates in Pinocchio's order, e.g. ``(q11, q12, q13, q21, q22, q23,
        q4, rho)`` (R-Min) or ``(q11, q12, q21, q22)`` (five-bar).
    n_per_leg : int
        Joints per leg k (3 for R-Min, 2 for the five-bar).
    n_leg_coordinates : int
        Leg coordinates 2k: the first slots of the tree order ``x_tree``.
    n : int
        Number of paper coordinates ``[qa; qd; p]`` (8 or 6).
    nd : int
        Number of passive angles ``qd`` (4 or 2).
    polar_output : bool
        The tree ends with tree coordinates of P, the polar ``(q4, rho)`` of a bar from
        A (Appendix A) (R-Min); else P is the tip of leg 1.
    tree_of_qa, tree_of_qd : numpy.ndarray
        Tree indices of ``qa`` and of ``qd`` (leg 1's, then leg 2's).
    bar_index : tuple of int
        Tree indices of P's tree coordinates ``(q4, rho)`` (empty without).
    bar_joints : tuple of int
        Pinocchio joint ids of ``(q4, rho)`` (empty without).
    x_of_tree : numpy.ndarray
        Paper index of each slot of ``x_tree``: ``x_tree = x[x_of_tree]``.
    tree_of_x : numpy.ndarray
        The inverse permutation: ``x = x_tree[tree_of_x]``.
    ix_x_of_tree, ix_tree_of_x : tuple of numpy.ndarray
        ``np.ix_`` of the two permutations, for matrices (``H_tree = H[ix_x_of_tree]``).
    tip_joints : tuple of int
        Pinocchio joint ids carrying the leg tips (the closure points of Eq. 1).
    tip_offsets : tuple of tuple of float
        Position of each tip in its joint frame [m].
    planar_tips : bool
        Both tips lie on their joint's x axis (offsets ``(o, 0, 0)``).
    support_masks : numpy.ndarray
        ``support_masks[j, v]`` is 1 when velocity ``v`` moves joint ``j`` (njoints x nv).
    tip_masks : numpy.ndarray
        The rows of ``support_masks`` of the two tip joints (2 x nv).
    closure_rows : int
        Rows of ``phi`` (Eq. 1): 4.
    actuated : tuple of str
        ``qa``: the motors (``q11, q21``).
    passive : tuple of str
        ``qd`` of the geometrico-static model (``Equilibrium.qd``, Sec. 3.1.1).
    unactuated : tuple of str
        ``qu``: the passive coordinates of ``qg`` (R-Min ``q12, q22``; none for the
        five-bar, whose closure leaves no free passive joint).
    generalized : tuple of str
        ``qg = [qa; qu]`` of the dynamics (Eqs. 17-19).
    dependent : tuple of str
        ``qc``: the passive angles solved by the closure, then ``x, z`` of P.
    dependent_tree : tuple of str
        Tree coordinates solved by the closure (those angles, then P's tree coordinates).
    distal_passive : tuple of str
        Passive angles of the free motion the motors do not fix, followed during
        tracking and stopped by a mechanical stop (Fig. 8(c), Sec. 5.3): R-Min's
        ``q13, q23``; none when ``qu`` is empty.
    springs : tuple of LinearSpring or TorsionSpring
        The springs Pinocchio's model lacks, on their tree coordinates.
    straight_legs_exact : bool
        No free motion: the straight-leg closed form (Fig. 2(a)) is the equilibrium,
        Newton starts from it whatever the guess.
    block_kernel : bool
        Free motion with the closure Jacobian w.r.t. qdp in the block form ``[[A1, 0,
        -I], [0, A2, -I]]`` whose kernel has a closed form
        (:func:`rmin_pin.statics.stability.reduced_hessian_eigenvalues`).
    bar_coordinates : callable
        P's tree coordinates from ``p = (x, z)``: ``(q4, rho)`` (Appendix A) or none.
    loop_points : str
        The two points whose circles meet at P (for error messages).
    nominal : tuple of float
        ``qg`` near the middle of the working mode, centre of sampled states [rad].
    rest_guess : tuple of float
        ``qg`` from which the free-equilibrium search starts [rad].
    """

    coordinate_names: tuple[str, ...]
    n_per_leg: int
    n_leg_coordinates: int
    n: int
    nd: int
    polar_output: bool
    tree_of_qa: np.ndarray
    tree_of_qd: np.ndarray
    bar_index: tuple[int, ...]
    bar_joints: tuple[int, ...]
    x_of_tree: np.ndarray
    tree_of_x: np.ndarray
    ix_x_of_tree: tuple[np.ndarray, ...]
    ix_tree_of_x: tuple[np.ndarray, ...]
    tip_joints: tuple[int, int]
    tip_offsets: tuple[tuple[float, float, float], tuple[float, float, float]]
    planar_tips: bool
    support_masks: np.ndarray
    tip_masks: np.ndarray
    closure_rows: int
    actuated: tuple[str, ...]
    passive: tuple[str, ...]
    unactuated: tuple[str, ...]
    generalized: tuple[str, ...]
    dependent: tuple[str, ...]
    dependent_tree: tuple[str, ...]
    distal_passive: tuple[str, ...]
    springs: tuple[LinearSpring | TorsionSpring, ...]
    straight_legs_exact: bool
    block_kernel: bool
    bar_coordinates: Callable[[float, float], tuple[float, ...]]
    loop_points: str
    nominal: tuple[float, ...]
    rest_guess: tuple[float, ...]

    @property
    def tip_offset_x(self) -> tuple[float, float]:
        """The x component of each tip offset [m] (the whole offset when planar)."""
        return self.tip_offsets[0][0], self.tip_offsets[1][0]

    @property
    def tree(self) -> tuple[str, ...]:
        """The tree coordinates (:attr:`coordinate_names`)."""
        return self.coordinate_names

    @property
    def n_generalized(self) -> int:
        """Size of ``qg`` (4 or 2)."""
        return len(self.generalized)

    @property
    def has_unactuated(self) -> bool:
        """True when ``qg`` has unactuated coordinates ``qu`` (R-Min)."""
        return bool(self.unactuated)

    @property
    def friction_joints(self) -> tuple[str, ...]:
        """Default joints of :class:`rmin_pin.dynamics.friction.PassiveFriction`: the
        passive joints ``qd``."""
        return self.passive

    @property
    def linear_springs(self) -> tuple[LinearSpring, ...]:
        """The springs along prismatic joints (R-Min's preload bar)."""
        return tuple(s for s in self.springs if isinstance(s, LinearSpring))

    @property
    def torsion_springs(self) -> tuple[TorsionSpring, ...]:
        """The torsion springs on revolute joints."""
        return tuple(s for s in self.springs if isinstance(s, TorsionSpring))

    def generalized_from_statics(self, qa, qd) -> np.ndarray:
        """``qg`` of the statics coordinates ``qa`` and ``qd`` (``Equilibrium.qa, .qd``)."""
        values = dict(zip(self.actuated, np.asarray(qa, dtype=float).tolist(), strict=True))
        values.update(zip(self.passive, np.asarray(qd, dtype=float).tolist(), strict=True))
        return np.array([values[name] for name in self.generalized])

    def distal_passive_in_statics(self) -> tuple[int, ...]:
        """Positions of :attr:`distal_passive` in ``qd`` of the statics."""
        return tuple(self.passive.index(n) for n in self.distal_passive)

    def distal_passive_in_dependent(self) -> tuple[int, ...]:
        """Positions of :attr:`distal_passive` in ``qc``."""
        return tuple(self.dependent.index(n) for n in self.distal_passive)

    def column_names(self) -> dict[str, tuple[str, ...]]:
        """Column names of the sampled arrays of a run (``Trajectory.to_frame()``,
        ``TrackingResult.to_frame()``): each array's name and the coordinate of the
        column, ``qg.q11``, ``q.rho``, ``p.x``, ``tau.q11``."""
        motors = self.actuated
        names: dict[str, tuple[str, ...]] = {
            "qg": self.generalized, "dqg": self.generalized, "ddqg": self.generalized,
            "q": self.tree, "dq": self.tree, "qc": self.dependent, "tau": motors,
            "command": motors, "qa_ref": motors, "dqa_ref": motors, "p": ("x", "z"),
            "p_ref": ("x", "z"), "passive": self.distal_passive,
            "passive_ref": self.distal_passive,
        }  # fmt: skip
        return {key: tuple(f"{key}.{n}" for n in cols) for key, cols in names.items()}

    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        sidecar: Mapping[str, Any] | None = None,
        seeds: tuple[tuple[float, ...], tuple[float, ...]] | None = None,
    ) -> TreeLayout:
        """The structure of a Pinocchio model of a two-leg planar robot.

        The model's joints are named after the tree coordinates (``q11 ... q1k``,
        ``q21 ... q2k``, then P's tree coordinates ``q4``, ``rho`` if any), with the
        legs first, and its frames ``leg1_tip``, ``leg2_tip`` are the closure points.

        Parameters
        ----------
        model : pinocchio.Model
        sidecar : mapping, optional
            The closure sidecar of the family generator: its ``actuated`` joints
            (default ``q11, q21``), its ``preload_spring`` (default none) and, if any,
            ``torsion_springs`` (``joint``, ``stiffness`` [N m/rad], ``rest`` [rad]; the
            family generators write none).
        seeds : (tuple, tuple), optional
            ``(nominal, rest_guess)`` of ``qg`` (default: zeros).

        Raises
        ------
        ModelError
            If a joint or a tip frame is missing, or the legs do not come first.
        """
        sidecar = {} if sidecar is None else sidecar
        names = tuple(model.names[j] for j in range(1, model.njoints))
        k = sum(1 for name in names if name.startswith("q1"))
        bar = "q4" in names and "rho" in names
        legs = [[f"q{i}{j}" for j in range(1, k + 1)] for i in (1, 2)]
        missing = [c for c in legs[0] + legs[1] if c not in names]
        if k < 2 or missing:
            raise ModelError(f"the model's joints {list(names)} lack leg coordinates {missing}")
        leg1 = [names.index(c) for c in legs[0]]
        leg2 = [names.index(c) for c in legs[1]]
        m = 2 * k
        if sorted(leg1 + leg2) != list(range(m)):
            raise ModelError("the URDF must list the two legs' joints before the preload bar")
        actuated = tuple(sidecar.get("actuated", (legs[0][0], legs[1][0])))
        if actuated != (legs[0][0], legs[1][0]):
            raise ModelError(
                f"the actuated joints must be the first joint of each leg, got {list(actuated)}"
            )
        nd = 2 * (k - 1)
        n = 2 + nd + 2
        # paper slot of each leg coordinate: q11 -> 0, q21 -> 1, q1j -> 2.., q2j -> 2+k-1..
        x_of_legs = [0, *range(2, 2 + k - 1), 1, *range(2 + k - 1, 2 + nd)]
        tree_legs = np.array(leg1 + leg2)
        x_of_tree = np.concatenate([np.array(x_of_legs)[np.argsort(tree_legs)], [n - 2, n - 1]])
        tree_of_x = np.argsort(x_of_tree)
        tips = []
        for i in (1, 2):
            frame = f"leg{i}_tip"
            if not model.existFrame(frame):
                raise ModelError(f"closure frame {frame!r} not in the URDF")
            tips.append(model.frames[model.getFrameId(frame)])
        tip_joints = (int(tips[0].parentJoint), int(tips[1].parentJoint))
        tip_offsets = tuple(tuple(t.placement.translation.tolist()) for t in tips)
        support = np.zeros((model.njoints, model.nv))
        for jid in range(model.njoints):
            for s in model.supports[jid]:
                if s > 0:
                    support[jid, model.joints[s].idx_v] = 1.0
        bar_index = (names.index("q4"), names.index("rho")) if bar else ()
        bar_names = tuple(names[i] for i in bar_index)
        # coordinate sets (module notes): qu = the first k - 2 passive joints of each leg
        passive_legs = [leg[1:] for leg in legs]
        free = (n - CLOSURE_ROWS - len(actuated)) // 2
        unactuated = tuple(leg[j] for j in range(free) for leg in passive_legs)
        solved = tuple(leg[j] for j in range(free, k - 1) for leg in passive_legs)
        springs: list[LinearSpring | TorsionSpring] = []
        spring = sidecar.get("preload_spring")
        if spring is not None:
            joint = str(spring.get("joint", "rho"))
            if joint not in names:
                raise ModelError(f"the spring's joint {joint!r} is not in the URDF")
            springs.append(LinearSpring(
                spring["stiffness"] * spring["count"], spring["rod_length"],
                spring["free_length"], joint, names.index(joint)))  # fmt: skip
        for t in sidecar.get("torsion_springs", ()):
            joint = str(t.get("joint"))
            if joint not in names[:m]:
                raise ModelError(f"torsion spring on {joint!r}: not a joint of the legs")
            stiffness, rest = float(t["stiffness"]), float(t.get("rest", 0.0))
            springs.append(TorsionSpring(stiffness, rest, joint, names.index(joint)))
        nominal, rest_guess = seeds if seeds is not None else ((0.0,) * (2 + len(unactuated)),) * 2
        return cls(
            coordinate_names=names,
            n_per_leg=k,
            n_leg_coordinates=m,
            n=n,
            nd=nd,
            polar_output=bar,
            tree_of_qa=_frozen([leg1[0], leg2[0]]),
            tree_of_qd=_frozen(leg1[1:] + leg2[1:]),
            bar_index=bar_index,
            bar_joints=tuple(i + 1 for i in bar_index),
            x_of_tree=_frozen(x_of_tree),
            tree_of_x=_frozen(tree_of_x),
            ix_x_of_tree=np.ix_(x_of_tree, x_of_tree),
            ix_tree_of_x=np.ix_(tree_of_x, tree_of_x),
            tip_joints=tip_joints,
            tip_offsets=tip_offsets,  # type: ignore[arg-type]
            planar_tips=all(o[1] == 0.0 and o[2] == 0.0 for o in tip_offsets),
            support_masks=_frozen(support),
            tip_masks=_frozen(support[list(tip_joints)]),
            closure_rows=CLOSURE_ROWS,
            actuated=actuated,
            passive=tuple(c for leg in passive_legs for c in leg),
            unactuated=unactuated,
            generalized=actuated + unactuated,
            dependent=(*solved, "x", "z"),
            dependent_tree=solved + bar_names,
            distal_passive=solved if unactuated else (),
            springs=tuple(springs),
            straight_legs_exact=not unactuated,
            block_kernel=bool(unactuated),
            bar_coordinates=polar_coordinates if bar else _no_tree_coordinates,
            loop_points=f"O1{k} and O2{k}",
            nominal=tuple(nominal),
            rest_guess=tuple(rest_guess),
        )
