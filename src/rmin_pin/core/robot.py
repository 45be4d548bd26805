"""The robot model: Pinocchio tree + planar loop closures, named points and energy.

Two coordinate sets are used, each stated once here:

* **tree coordinates** ``q`` (Pinocchio's order, ``Robot.coordinate_names``):
  R-Min ``[q11, q12, q13, q21, q22, q23, q4, rho]``, five-bar ``[q11, q12, q21, q22]``;
* **paper coordinates** ``x = [qa; qd; p]`` of Sec. 3.1.1: ``qa = [q11, q21]``,
  ``qd = [q12, q13, q22, q23]`` (R-Min) or ``[q12, q22]`` (five-bar), ``p = [x, z]``.
  The closure equations (1) read ``phi_i = tip_i(qa, qd) - p`` in these coordinates,
  four equations for both robots, and ``lam`` (Eq. 3) is dual to
  ``phi = [phi_1x, phi_1z, phi_2x, phi_2z]``.

For R-Min the two sets differ by the polar map ``q4 = atan2(z, x)``, ``rho = |p|``
(Appendix A). Gravity, its derivatives and the static torque of the closure forces
come from Pinocchio; the preload spring (Eq. A7), which Pinocchio cannot model, is
added by hand.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rmin_pin.core.checks import check_vector
from rmin_pin.core.geometry import polar_chain_rule, polar_coordinates
from rmin_pin.core.layout import TreeLayout
from rmin_pin.core.pinocchio_interop import (
    PROXIMAL_MAX_ITER,
    PROXIMAL_MU,
    closure_constraint_models,
    constraint_datas,
    proximal_settings,
)
from rmin_pin.core.urdf_import import check_model
from rmin_pin.core.visual import build_collision_model, build_visual_model
from rmin_pin.errors import ModelError
from rmin_pin.robots.parameters import GRAVITY, RobotParameters
from rmin_pin.robots.urdf import bar_points, closure_sidecar, dynamics_seeds, urdf_string

__all__ = ["Robot", "LagrangianTerms", "PointForce"]

_XZ = (0, 2)  # rows of the planar plane in a 3-D vector


@dataclass(frozen=True, eq=False)
class PointForce:
    """A constant (conservative) world force applied at a named point (Eq. A8).

    Attributes
    ----------
    point : str
        Name of the point (see :meth:`Robot.point_names`), e.g. ``"O23"``, or
        ``"link_22@0.1"`` for a point 0.1 m along link (2, 2) from O22.
    force : numpy.ndarray
        Force ``[fx, fz]`` in the world (x, z) plane [N].
    """

    point: str
    force: np.ndarray


@dataclass(frozen=True, eq=False)
class LagrangianTerms:
    """Derivatives of ``L = U + phi^T lam`` in paper coordinates x (Eqs. 3-5)."""

    gradient: np.ndarray  #: dL/dx, shape (n,)
    hessian: np.ndarray  #: d2L/dx2, shape (n, n)
    phi: np.ndarray  #: closure residual (4,) [m]
    jacobian: np.ndarray  #: dphi/dx, shape (4, n)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-D cross product (faster than numpy's for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class Robot:
    """A planar robot of the paper on Pinocchio: the opened tree and its closures.

    Build it with :func:`load` (a built-in name, a design file or a design, with
    overrides) or :func:`load_files` (a URDF and its closure sidecar). A ``Robot``
    owns a Pinocchio ``Model`` and its ``Data``: it is cheap to create and not meant
    to be shared between threads. It pickles by its design (a worker rebuilds it).
    Its ``layout`` (:class:`~rmin_pin.core.layout.TreeLayout`) maps the paper's
    coordinates to the tree; the solvers keep their own per-robot state, not on the
    robot.

    Parameters
    ----------
    params : RobotParameters
        The design (Tables 1-2 for the built-in robots).
    urdf : str, optional
        URDF text of the opened tree; default: written from the design. When given,
        the Pinocchio model built from it is checked against the design
        (:func:`rmin_pin.core.urdf_import.check_model`).
    sidecar : dict, optional
        Closure sidecar (see :mod:`rmin_pin.robots.urdf`); default: written from the
        design.

    Raises
    ------
    ModelError
        A URDF that Pinocchio cannot read or that contradicts the design.
    """

    def __init__(
        self, params: RobotParameters, urdf: str | None = None, sidecar: dict | None = None
    ) -> None:
        if not isinstance(params, RobotParameters):
            raise TypeError(f"expected a design (RobotParameters), got {type(params).__name__}")
        self.params = params
        self.design = params
        self.name = params.name
        self.design_hash = params.design_hash
        given = urdf is not None
        urdf = urdf_string(params) if urdf is None else urdf
        sidecar = closure_sidecar(params) if sidecar is None else sidecar
        try:
            self.model = pin.buildModelFromXML(urdf)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError
            raise ModelError(f"cannot build a Pinocchio model from the URDF: {exc}") from exc
        if given:
            check_model(self.model, params)
        self.model.gravity.linear = np.array([0.0, 0.0, -GRAVITY])
        self.data = self.model.createData()
        self.urdf = urdf
        self.sidecar = sidecar
        self.coordinate_names: tuple[str, ...] = tuple(sidecar["coordinates"])
        names = [self.model.names[j] for j in range(1, self.model.njoints)]
        if names != list(self.coordinate_names):
            raise ModelError(
                f"URDF joints {names} do not match the sidecar coordinates "
                f"{list(self.coordinate_names)}"
            )
        self.nq = self.model.nq
        #: the structure: index maps paper <-> tree coordinates, coordinate sets, springs
        self.layout = TreeLayout.from_model(self.model, sidecar, dynamics_seeds(params))
        self.n_per_leg = self.layout.n_per_leg
        self.nd = self.layout.nd  #: number of passive angles qd
        self.n = self.layout.n  #: number of paper coordinates
        self._jid = {n: self.model.getJointId(n) for n in self.coordinate_names}
        self._fid = {}
        for c in sidecar["closures"]:
            for key in ("frame1", "frame2"):
                fname = c[key]
                if not self.model.existFrame(fname):
                    raise ModelError(f"closure frame {fname!r} not in the URDF")
                self._fid[fname] = self.model.getFrameId(fname)
        layout = self.layout
        end_effector = sidecar.get("end_effector", "leg1_tip")
        self._points = self._build_points(end_effector, bar_points(params))
        m = layout.n_leg_coordinates  # tree order of the solvers: the legs, then p
        self._jac_t_template = np.zeros((4, self.n))
        self._jac_t_template[0::2, m] = -1.0
        self._jac_t_template[1::2, m + 1] = -1.0
        #: the structure's springs as plain tuples (hot paths): along rho (Eq. A7)
        #: ``(index, kt, l4, l0)``, torsion springs ``(index, k, rest)``
        self._linear_springs = tuple(
            (s.tree_index, s.kt, s.rod_length, s.free_length) for s in layout.linear_springs
        )
        self._torsion_springs = tuple(
            (s.tree_index, s.stiffness, s.rest) for s in layout.torsion_springs
        )
        self._zero_force = pin.Force.Zero()
        self._fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            self._fext.append(pin.Force.Zero())
        #: the closures as Pinocchio's own vectors (``pin.constraintDynamics`` takes them)
        self.constraint_models = closure_constraint_models(
            self.model, sidecar["closures"], self._fid)
        #: (frame1, frame2) ids of each closure, for closure_residual
        self._closure_frames = tuple(
            (self._fid[c["frame1"]], self._fid[c["frame2"]]) for c in sidecar["closures"]
        )
        self.constraint_datas = constraint_datas(self.constraint_models)

    # ---------------------------------------------------------------- geometry
    @functools.cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Pinocchio visual model: URDF visuals and joint spheres (built on first use,
        :func:`rmin_pin.core.visual.build_visual_model`)."""
        return build_visual_model(self.model, self.urdf, self.params)

    @functools.cached_property
    def collision_model(self) -> pin.GeometryModel:
        """Pinocchio collision model: a capsule per link (built on first use,
        :func:`rmin_pin.core.visual.build_collision_model`)."""
        return build_collision_model(self.model, self.params)

    # ------------------------------------------------------------------ points
    def _build_points(
        self, end_effector: str, extra: dict[str, tuple[str, tuple[float, float, float]]]
    ) -> dict[str, tuple[int, np.ndarray]]:
        """Named points as (joint id, offset in the joint frame): the joints ``O_ij``,
        centres of mass ``S_ij`` and tips ``T_i`` of the legs, P at the end-effector
        frame and the generator's ``extra`` points (joint name, offset)."""
        pts: dict[str, tuple[int, np.ndarray]] = {"A": (0, np.zeros(3))}
        k = self.n_per_leg
        for i in (1, 2):
            for j in range(1, k + 1):
                jid = self._jid[f"q{i}{j}"]
                link = self.params.legs[i - 1][j - 1]
                pts[f"O{i}{j}"] = (jid, np.zeros(3))
                pts[f"S{i}{j}"] = (jid, np.array([link.com, 0.0, 0.0]))
            pts[f"T{i}"] = (self.layout.tip_joints[i - 1], np.array(self.layout.tip_offsets[i - 1]))
        if not self.model.existFrame(end_effector):
            raise ModelError(f"end-effector frame {end_effector!r} not in the URDF")
        frame = self.model.frames[self.model.getFrameId(end_effector)]
        pts["P"] = (int(frame.parentJoint), frame.placement.translation.copy())
        for name, (joint, offset) in extra.items():
            pts[name] = (self._jid[joint], np.array(offset, dtype=float))
        return pts

    def point_names(self) -> list[str]:
        """Names of the points of this robot (``O_ij``, ``S_ij``, ``P``, ...)."""
        return sorted(self._points)

    def link_names(self) -> list[str]:
        """Names of the links that carry points ``"<link>@<distance>"``."""
        return [f"link_{i}{j}" for i in (1, 2) for j in range(1, self.n_per_leg + 1)]

    def _resolve_point(self, name: str) -> tuple[int, np.ndarray]:
        if name in self._points:
            return self._points[name]
        if "@" in name:
            link, _, dist = name.partition("@")
            if link in self.link_names():
                try:
                    d = float(dist)
                except ValueError:
                    d = math.nan
                if not math.isfinite(d):
                    raise ModelError(f"bad distance in point name {name!r}")
                i, j = int(link[-2]), int(link[-1])
                length = self.params.legs[i - 1][j - 1].length
                if not 0.0 <= d <= length:
                    raise ModelError(
                        f"point {name!r} is off {link}: the distance from O{i}{j} must be in "
                        f"[0, {length:g}] m (the link's length), got {d:g} m"
                    )
                return self._jid["q" + link[-2:]], np.array([d, 0.0, 0.0])
        raise ModelError(
            f"unknown point {name!r}; points of {self.name} are {', '.join(self.point_names())}"
            f" or '<link>@<distance>' with link in {', '.join(self.link_names())}"
        )

    # --------------------------------------------------------- coordinates
    def tree_configuration(self, x: np.ndarray) -> np.ndarray:
        """Tree coordinates q from paper coordinates x = [qa; qd; p]."""
        layout = self.layout
        q = np.empty(self.nq)
        q[layout.tree_of_qa] = x[0:2]
        q[layout.tree_of_qd] = x[2 : 2 + self.nd]
        if layout.polar_output:
            q[list(layout.bar_index)] = polar_coordinates(x[-2], x[-1])
        return q

    def paper_configuration(self, q: np.ndarray) -> np.ndarray:
        """Paper coordinates x = [qa; qd; p] from tree coordinates q."""
        q = check_vector("q", q, self.nq)
        x = np.empty(self.n)
        x[0:2] = q[self.layout.tree_of_qa]
        x[2 : 2 + self.nd] = q[self.layout.tree_of_qd]
        x[-2:] = self.point("P", q)
        return x

    # ---------------------------------------------------------- kinematics
    def point(self, name: str, q: np.ndarray) -> np.ndarray:
        """World (x, z) position of a named point at tree configuration q [m]."""
        q = check_vector("q", q, self.nq)
        jid, off = self._resolve_point(name)
        pin.forwardKinematics(self.model, self.data, q)
        return (self.data.oMi[jid].act(off))[list(_XZ)]

    def points(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """All named points at q, as a dict name -> (x, z) [m]."""
        q = check_vector("q", q, self.nq)
        pin.forwardKinematics(self.model, self.data, q)
        return {n: self.data.oMi[j].act(o)[list(_XZ)] for n, (j, o) in self._points.items()}

    def _point_jacobian3(self, jid: int, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear (3 x nv) and angular (3 x nv) Jacobians of a body point at world c.

        Requires ``computeJointJacobians`` at the current q.
        """
        J = pin.getJointJacobian(self.model, self.data, jid, pin.LOCAL_WORLD_ALIGNED)
        rx, ry, rz = (c - self.data.oMi[jid].translation).tolist()
        # v_c = v_o + w x r = v_o - r x w, written out (np.cross costs ~15 us a call)
        lin = J[:3].copy()
        wx, wy, wz = J[3], J[4], J[5]
        lin[0] += wy * rz - wz * ry
        lin[1] += wz * rx - wx * rz
        lin[2] += wx * ry - wy * rx
        return lin, J[3:]

    def point_jacobian(self, name: str, q: np.ndarray) -> np.ndarray:
        """Planar Jacobian d(x, z)/dq (2 x nq) of a named point in tree coordinates."""
        q = check_vector("q", q, self.nq)
        jid, off = self._resolve_point(name)
        pin.computeJointJacobians(self.model, self.data, q)
        c = self.data.oMi[jid].act(off)
        lin, _ = self._point_jacobian3(jid, c)
        return lin[list(_XZ)]

    def closure_residual(self, q: np.ndarray) -> np.ndarray:
        """Planar residual of the tree's loop closures, frame1 - frame2 in (x, z).

        R-Min: ``[tip1 - P, tip2 - P]`` (4,); five-bar: ``tip1 - tip2`` (2,) [m].
        """
        q = check_vector("q", q, self.nq)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf
        out: list[float] = []
        for f1, f2 in self._closure_frames:
            a, b = oMf[f1].translation.tolist(), oMf[f2].translation.tolist()
            out += (a[0] - b[0], a[2] - b[2])  # (x, z)
        return np.array(out)

    def closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`closure_residual` in tree coordinates (full row rank)."""
        q = check_vector("q", q, self.nq)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        rows = []
        for c in self.sidecar["closures"]:
            Ja = pin.getFrameJacobian(
                self.model, self.data, self._fid[c["frame1"]], pin.LOCAL_WORLD_ALIGNED
            )
            Jb = pin.getFrameJacobian(
                self.model, self.data, self._fid[c["frame2"]], pin.LOCAL_WORLD_ALIGNED
            )
            rows.append((Ja - Jb)[list(_XZ)])
        return np.vstack(rows)

    def proximal_settings(self, mu: float = PROXIMAL_MU, max_iter: int = PROXIMAL_MAX_ITER):
        """New ``pin.ProximalSettings`` with which ``pin.constraintDynamics`` solves the
        closures (``mu > 0``: their y rows are zero; recipe in ``docs/pinocchio.md``)."""
        return proximal_settings(mu, max_iter)

    def spring_force(self, q: np.ndarray) -> np.ndarray:
        """Tree joint force of the springs, which a ``pin.Model`` lacks: the preload
        spring's ``kt (l4 - rho - l0)`` on rho (Eq. A7), a torsion spring's
        ``-k (q - rest)`` on its joint (zero without springs) (nq,) [N or N m]."""
        f = np.zeros(self.nq)
        for i, kt, l4, l0 in self._linear_springs:
            f[i] += kt * (l4 - q[i] - l0)
        for i, k, rest in self._torsion_springs:
            f[i] -= k * (q[i] - rest)
        return f

    # ------------------------------------------------------------- energy
    def spring_energy(self, q: np.ndarray) -> float:
        """Spring energy: the preload spring's Us = 1/2 kt (l4 - rho - l0)^2 (Eq. A7) and
        the torsion springs' [J] (zero without springs)."""
        energy = 0.0
        for i, kt, l4, l0 in self._linear_springs:
            energy += 0.5 * kt * (l4 - q[i] - l0) ** 2
        for i, k, rest in self._torsion_springs:
            energy += 0.5 * k * (q[i] - rest) ** 2
        return energy

    def potential_energy(
        self,
        q: np.ndarray,
        payload: float = 0.0,
        forces: tuple[PointForce, ...] = (),
    ) -> float:
        """Potential energy U (Eq. A8) at tree configuration q [J].

        Gravity from Pinocchio's ``computePotentialEnergy`` (Eqs. A1-A6), plus the
        preload spring (A7), a payload of mass ``payload`` [kg] at P and the
        potential ``-p_c^T f`` of constant forces at named points.
        """
        q = check_vector("q", q, self.nq)
        U = pin.computePotentialEnergy(self.model, self.data, q) + self.spring_energy(q)
        if payload:
            U += payload * GRAVITY * self.point("P", q)[1]
        for f in forces:
            U -= float(self.point(f.point, q) @ f.force)
        return float(U)

    def potential_gradient(self, q: np.ndarray) -> np.ndarray:
        """dU/dq in tree coordinates (gravity from Pinocchio + spring)."""
        q = check_vector("q", q, self.nq)
        g = pin.computeGeneralizedGravity(self.model, self.data, q).copy()
        self._add_spring(q, g, None)
        return g

    def potential_hessian(self, q: np.ndarray) -> np.ndarray:
        """d2U/dq2 in tree coordinates (Pinocchio gravity derivatives + spring)."""
        q = check_vector("q", q, self.nq)
        H = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q).copy()
        self._add_spring(q, None, H)
        return H

    def _add_spring(self, q: np.ndarray, g: np.ndarray | None, H: np.ndarray | None) -> None:
        for k, kt, l4, l0 in self._linear_springs:
            if g is not None:
                g[k] -= kt * (l4 - q[k] - l0)
            if H is not None:
                H[k, k] += kt
        for k, stiffness, rest in self._torsion_springs:
            if g is not None:
                g[k] += stiffness * (q[k] - rest)
            if H is not None:
                H[k, k] += stiffness

    # ------------------------------------------------ Lagrangian in paper x
    def lagrangian_terms(
        self,
        x: np.ndarray,
        lam: np.ndarray,
        payload: float = 0.0,
        forces: tuple[PointForce, ...] = (),
    ) -> LagrangianTerms:
        """Gradient and Hessian of L = U + phi^T lam in paper coordinates (Eqs. 3-5).

        Exact second derivatives: one call of Pinocchio's
        ``computeStaticTorqueDerivatives`` with the multipliers (and the external
        forces) applied as forces at their points, corrected for Pinocchio's
        convention that a force given in a joint frame turns with the body (here the
        forces are fixed in the world); the polar map of the preload bar (Appendix A)
        and the spring (Eq. A7) are differentiated by hand.

        Parameters
        ----------
        x : numpy.ndarray
            Paper coordinates ``[qa; qd; p]``.
        lam : numpy.ndarray
            Lagrange multipliers (4,) [N].
        payload : float
            Mass at P [kg].
        forces : tuple of PointForce
            Constant external forces at points of the legs (or at P).
        """
        layout = self.layout
        x_tree = np.asarray(x, dtype=float)[layout.x_of_tree]
        grad, hess, phi, jac = self.terms_tree_order(
            x_tree, np.asarray(lam, dtype=float), payload, forces
        )
        t = layout.tree_of_x
        return LagrangianTerms(
            gradient=grad[t], hessian=hess[layout.ix_tree_of_x], phi=phi, jacobian=jac[:, t]
        )

    def terms_tree_order(
        self,
        x_tree: np.ndarray,
        lam: np.ndarray,
        payload: float = 0.0,
        forces: tuple[PointForce, ...] = (),
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`lagrangian_terms` in *tree order* ``x_tree = [leg coordinates; p]``.

        Leg coordinates in Pinocchio's order (``q11, q12, q13, q21, q22, q23``), then
        ``p``, so that every block is a slice. Returns ``(gradient, hessian, phi,
        jacobian)``. The general path (any external forces at points of the legs): the
        Newton solvers use it through :class:`rmin_pin.statics.kkt.GeneralKKT` when there are
        external forces, and the tests take it as the reference of the planar fast
        path :class:`rmin_pin.statics.kkt.PlanarKKT`.
        """
        model, data = self.model, self.data
        layout = self.layout
        m, n = layout.n_leg_coordinates, self.n
        q = np.empty(self.nq)
        q[:m] = x_tree[:m]
        px, pz = float(x_tree[m]), float(x_tree[m + 1])
        if layout.polar_output:
            r = math.sqrt(px * px + pz * pz)
            q[m] = math.atan2(pz, px)
            q[m + 1] = r
        pin.forwardKinematics(model, data, q)
        oMi = data.oMi
        lam1x, lam1z, lam2x, lam2z = lam.tolist()
        dtau, tau, LX, LZ, C, fpx, fpz = self._point_loads(
            q, oMi, lam1x, lam1z, lam2x, lam2z, forces
        )
        grad = np.empty(n)
        grad[:m] = tau[:m]
        grad[m] = -(lam1x + lam2x) - fpx
        grad[m + 1] = -(lam1z + lam2z) - fpz + payload * GRAVITY
        hess = np.zeros((n, n))
        hess[:m, :m] = dtau[:m, :m]
        phi = np.array([C[0][0] - px, C[0][2] - pz, C[1][0] - px, C[1][2] - pz])
        jac = self._jac_t_template.copy()
        jac[0::2, :m] = LX[:2, :m]
        jac[1::2, :m] = LZ[:2, :m]
        for i, stiffness, rest in self._torsion_springs:  # torsion springs on leg joints
            grad[i] += stiffness * (x_tree[i] - rest)
            hess[i, i] += stiffness
        if layout.polar_output:
            # springs along rho (A7), then the polar map (q4, rho) -> (x, z)
            g_rho = tau[m + 1]
            kt = 0.0
            for _, k_s, l4, lf in self._linear_springs:
                g_rho -= k_s * (l4 - r - lf)
                kt += k_s
            (h44, h4r), (hr4, hrr) = dtau[m : m + 2, m : m + 2].tolist()
            bar = polar_chain_rule(px, pz, tau[m], g_rho, h44, h4r, hr4, hrr + kt)
            hess[m, m], hess[m, m + 1], hess[m + 1, m], hess[m + 1, m + 1] = bar[2:]
            grad[m] += bar.grad_x
            grad[m + 1] += bar.grad_z
        return grad, hess, phi, jac

    def _point_loads(self, q, oMi, lam1x, lam1z, lam2x, lam2z, forces):
        """Closure forces at the tips and external forces at points of the legs."""
        model, data = self.model, self.data
        layout = self.layout
        jids: tuple[int, ...] | list[int] = layout.tip_joints
        offs: tuple[tuple[float, ...], ...] | list[tuple[float, ...]] = layout.tip_offsets
        ws = [(lam1x, lam1z), (lam2x, lam2z)]
        fpx = fpz = 0.0
        if forces:
            jids, offs = list(jids), list(offs)
            for f in forces:
                if f.point == "P":
                    fpx += float(f.force[0])
                    fpz += float(f.force[1])
                    continue
                jid, off = self._resolve_point(f.point)
                if jid in layout.bar_joints:
                    raise ModelError(f"forces on the preload bar ({f.point}) are not supported")
                jids.append(jid)
                offs.append(tuple(off.tolist()))
                ws.append((-float(f.force[0]), -float(f.force[1])))
        C = []
        local: dict[int, list[float]] = {}
        for jid, (ox, oy, oz), (wx, wz) in zip(jids, offs, ws, strict=True):
            (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2), _ = oMi[
                jid
            ].homogeneous.tolist()
            C.append(
                (
                    t0 + r00 * ox + r01 * oy + r02 * oz,
                    t1 + r10 * ox + r11 * oy + r12 * oz,
                    t2 + r20 * ox + r21 * oy + r22 * oz,
                )
            )
            # Pinocchio's fext is applied to the body (tau -= J^T f): f = -w, in the
            # joint frame: linear -R^T w, moment off x linear
            fx, fy, fz = -(r00 * wx + r20 * wz), -(r01 * wx + r21 * wz), -(r02 * wx + r22 * wz)
            v = [fx, fy, fz, oy * fz - oz * fy, oz * fx - ox * fz, ox * fy - oy * fx]
            if jid in local:
                v = [a + b for a, b in zip(local[jid], v, strict=True)]
            local[jid] = v
        fext = self._fext
        try:
            for jid, v in local.items():
                fext[jid] = pin.Force(np.array(v))
            dtau = pin.computeStaticTorqueDerivatives(model, data, q, fext)
            tau = data.tau.copy()
        finally:
            for jid in local:
                fext[jid] = self._zero_force
        # planar mechanism: joint axes along y, points and forces in (x, z)
        J = data.J  # world-frame joint Jacobians (filled by the call above)
        Ca = np.array(C)
        W = np.array(ws)
        masks = layout.tip_masks if len(jids) == 2 else layout.support_masks[list(jids)]
        Wy = J[4] * masks  # angular velocity (y) of each loaded body, (k, nv)
        LX = J[0] * masks + Wy * Ca[:, 2:3]  # linear Jacobian of c: v_O + omega x c
        LZ = J[2] * masks - Wy * Ca[:, 0:1]
        # remove Pinocchio's turning of body-fixed forces: + J_c^T (w x omega)
        dtau += (LZ * W[:, 0:1] - LX * W[:, 1:2]).T @ Wy

        return dtau, tau, LX, LZ, C, fpx, fpz

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, design={self.design_hash[:8]}, nq={self.nq}, "
            f"closures={len(self.constraint_models)})"
        )

    def __reduce__(self):
        # Pinocchio's RigidConstraintModel does not pickle: a robot travels as its design
        return (Robot, (self.params,))
