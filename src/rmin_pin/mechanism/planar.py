"""Vectorised planar kinematics and KKT terms of a mechanism's tree (the fast path).

Built once from the Pinocchio model (:class:`~rmin_pin.mechanism.model.MechanismModel`),
this kernel evaluates in a few array operations what the solvers need at ``(q, lam)``:
the gradient and Hessian of the Lagrangian ``L = U + lam . phi`` (Eq. 4), the closures
``phi`` and their Jacobian, the output and its Jacobian, and the positions of every
point. In the plane, joint k's frame has the orientation ``R_y(Theta_k) R0_k`` with
``Theta_k = Theta_parent + w_k q_k`` (``R0_k`` its orientation at q = 0,
:func:`neutral_rotations`; ``w_k = ±1`` for a revolute joint about ∓y) and the origin
``o_k = o_parent + R(Theta_parent) t_k + R(Theta_k) e_k q_k`` (``t_k`` its placement
and ``e_k`` a prismatic axis, turned by the ``R0`` of their frame into (x, z)), so with
``Anc`` the ancestor matrix ``Theta = Anc (w q)`` and ``o = Anc d``. Positions are
complex ``x + i z``; column k of a point's Jacobian is ``J_k = i w_k (p - o_k) +
R(Theta_k) e_k`` for the joints k that move it.

The loads ``f_p`` on the points (gravity at the centres of mass, ``lam`` at the closure
points, the tension of the springs between frames) enter only through two sums per
joint, ``C_k = sum_p conj(f_p)`` and ``D_k = sum_p conj(f_p) p`` over the points that k
moves: with ``g_k = i w_k (D_k - o_k C_k) + R(Theta_k) e_k C_k``,

    grad_k L = Re g_k,    d2L / dq_i dq_j = -w_i Im g_j   (i an ancestor of j, or j),

since ``d2 p / dq_i dq_j = w_i perp(J_j)`` (Pinocchio orders a parent before its
children, so the ancestor pairs are upper-triangular). Spring stiffnesses on joints add
a constant diagonal. The Pinocchio path of :class:`MechanismModel` computes the same
terms and a test holds the two together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rmin_pin.errors import ModelError

__all__ = ["PlanarKernel", "KernelPoint", "FrameSpring", "neutral_rotations", "planar_angle"]


def planar_angle(R: np.ndarray, what: str) -> float:
    """Counter-clockwise angle (x towards z) of the x axis of ``R``; ModelError when that
    axis leaves the (x, z) plane."""
    if abs(R[1, 0]) > 1e-9:
        raise ModelError(f"{what}: its x axis leaves the (x, z) plane")
    return math.atan2(R[2, 0], R[0, 0])


def neutral_rotations(model: pin.Model) -> list[np.ndarray]:
    """World rotation of every joint frame at ``q = 0`` (index 0: the universe).

    In a planar tree (every revolute axis along ±y in the world) joint k's frame turns as
    ``R_k(q) = R_y(Theta_k) R0_k`` with ``Theta_k`` the sum of ``w_i q_i`` over k and its
    ancestors: the kernel works with the points and axes ``R0_k x`` in (x, z), so a
    URDF's joint frames may be oriented anyhow (a CAD export's ``z`` axes)."""
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(model.nq))
    return [data.oMi[j].rotation.copy() for j in range(model.njoints)]


@dataclass(frozen=True)
class KernelPoint:
    """A point of the tree for the kernel: its joint id and (x, z) offset in that frame."""

    joint: int
    offset: tuple[float, float]
    angle: float = 0.0  #: the frame's angle in its joint (for an orientation output)


@dataclass(frozen=True)
class FrameSpring:
    """A linear spring between two points: ``U = k (|a - b| - l0)^2 / 2``."""

    name: str
    a: KernelPoint
    b: KernelPoint
    stiffness: float
    free_length: float


class PlanarKernel:
    """The planar tree and its loads as arrays (see the module docstring).

    Every quantity that is linear in ``v = [1, R(Theta), R(Theta) e q]`` — the joint
    origins, the point positions, the closure gaps, the gravity part of ``C, D`` and the
    masked positions of the point pairs — comes out of one matrix product ``X = G v``;
    the rest is a dozen small array operations. The kernel works in the solver's order
    of the coordinates, ``order`` (passive first, so that the Newton blocks are slices);
    :meth:`kkt_terms` returns the tree order.

    Parameters
    ----------
    model : pinocchio.Model
        The tree (one degree of freedom per joint, checked by the caller).
    w, prismatic_axis : numpy.ndarray
        Planar rate of each revolute velocity (0 for prismatic) and local prismatic axes.
    order : numpy.ndarray
        The solver's order of the tree coordinates (a permutation).
    closures : list of (KernelPoint, KernelPoint)
        The point pairs that coincide (``phi = a - b``, 2 rows each).
    linear_rows : (numpy.ndarray, numpy.ndarray), optional
        ``(A, d)``: rows ``phi = wrap(A q + d)`` after the point rows (tree order of
        ``q``), linear in ``q``: the orientation rows of planar welds.
    output : KernelPoint
        The output point; ``pose``: the output adds the frame's angle.
    masses : list of (KernelPoint, float)
        Centres of mass and masses [kg]; ``gravity`` [m/s²] along -z.
    frame_springs : list of FrameSpring
        Linear springs between two points.
    joint_stiffness, joint_force0 : numpy.ndarray
        Springs on joints: ``grad U += joint_stiffness * q + joint_force0`` (n, tree order).
    named : list of KernelPoint
        Points whose positions are returned (after all the others).

    Attributes
    ----------
    named0 : int
        Index of the first named point in the returned positions.
    """

    def __init__(
        self,
        model: pin.Model,
        w: np.ndarray,
        prismatic_axis: np.ndarray,
        *,
        order: np.ndarray,
        closures: list[tuple[KernelPoint, KernelPoint]],
        output: KernelPoint,
        pose: bool,
        masses: list[tuple[KernelPoint, float]],
        gravity: float,
        frame_springs: list[FrameSpring],
        joint_stiffness: np.ndarray,
        joint_force0: np.ndarray,
        named: list[KernelPoint],
        linear_rows: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        n = model.nv
        self.n = n
        A, d = linear_rows if linear_rows is not None else (np.zeros((0, n)), np.zeros(0))
        self.m = 2 * len(closures) + len(d)
        self._nw = len(d)
        self._A = np.ascontiguousarray(np.asarray(A, float)[:, order])  # solver order
        self._AT = np.ascontiguousarray(self._A.T)
        self._d = np.asarray(d, float)
        order = np.asarray(order, int)
        self.order = order
        self.inverse_order = np.argsort(order)
        parent_v = np.full(n, -1)  # velocity index of the parent joint (-1: universe)
        R0 = neutral_rotations(model)
        tc = np.zeros(n, complex)  # R0(parent) t_k in (x, z)
        e = np.zeros(n, complex)  # R0_k e_k: the prismatic axes in (x, z) at q = 0
        for j in range(1, model.njoints):
            v = model.joints[j].idx_v
            par = model.parents[j]
            parent_v[v] = model.joints[par].idx_v if par > 0 else -1
            t = R0[par] @ model.jointPlacements[j].translation
            tc[v] = complex(t[0], t[2])
            ax = R0[j] @ prismatic_axis[v]
            e[v] = complex(ax[0], ax[2])
        a = np.zeros(n)  # Theta(0) = 0: the placements' rotations are in R0
        w = w.astype(float)
        anc = np.zeros((n, n))  # anc[v, k] = 1: k is v or an ancestor of v
        for v in range(n):
            k = v
            while k >= 0:
                anc[v, k] = 1.0
                k = parent_v[k]
        self.frame_springs = frame_springs
        pairs = list(closures) + [(s.a, s.b) for s in frame_springs]
        self._nc, self._npair = len(closures), len(pairs)
        pts = [output] + [p for p, _ in masses] + named
        self.named0 = 1 + len(masses)
        self.points = pts

        # --- tree order: G maps v = [1, rot (n), rot e (n), rot e q (n)] to X
        def v_of(p: KernelPoint) -> int:
            return model.joints[p.joint].idx_v if p.joint > 0 else -1

        nv = 3 * n + 1
        T = np.zeros((n, nv), complex)  # u_k = rot(parent) t_k + rot_k e_k q_k
        for k in range(n):
            T[k, parent_v[k] + 1] = tc[k]
            T[k, 2 * n + 1 + k] = 1.0
        G_o = anc @ T  # joint origins o_k
        iw = 1j * w
        G_s = -iw[:, None] * G_o  # s_k = rot_k e_k - i w_k o_k
        G_s[np.arange(n), n + 1 + np.arange(n)] += 1.0

        def g_point(p: KernelPoint) -> np.ndarray:
            v = v_of(p)
            row = G_o[v].copy() if v >= 0 else np.zeros(nv, complex)
            row[v + 1] += complex(*p.offset)
            return row

        def mask(p: KernelPoint | None) -> np.ndarray:
            v = v_of(p) if p is not None else -1
            return anc[v] if v >= 0 else np.zeros(n)

        G_P = np.array([g_point(p) for p in pts]).reshape(len(pts), nv)
        G_d = np.array([g_point(pa) - g_point(pb) for pa, pb in pairs]).reshape(-1, nv)
        # gravity: C_k = sum conj(f) over the masses k moves, D_k = sum conj(f) p
        C = np.zeros(n, complex)
        G_D = np.zeros((n, nv), complex)
        for p, mass in masses:
            fc = np.conj(1j * gravity * mass)
            C += mask(p) * fc
            G_D += np.outer(mask(p) * fc, g_point(p))
        G_grav = iw[:, None] * G_D + C[:, None] * G_s  # grad U_gravity = Re g_grav
        # J^T (n x (npair + 1)): column c = J_a - J_b of a pair (the output last)
        ends: list[tuple[KernelPoint, KernelPoint | None]] = [*pairs, (output, None)]
        G_J = np.zeros((n, len(ends), nv), complex)
        for c, (pa, pb) in enumerate(ends):
            Q = mask(pa)[:, None] * g_point(pa)  # mask_a p_a - mask_b p_b
            dm = mask(pa) - mask(pb)
            if pb is not None:
                Q -= mask(pb)[:, None] * g_point(pb)
            G_J[:, c] = iw[:, None] * Q + dm[:, None] * G_s

        # --- the solver's order: permute every per-joint row and the columns of v
        cols = np.concatenate(([0], 1 + order, n + 1 + order, 2 * n + 1 + order))
        G = np.vstack([G_P, G_d, G_grav[order], G_J[order].reshape(-1, nv)])[:, cols]
        self._G = np.ascontiguousarray(G)
        self._sl_P = slice(0, len(pts))
        i0 = len(pts)
        self._sl_d = slice(i0, i0 + len(pairs))
        self._sl_phi = slice(i0, i0 + len(closures))
        i0 += len(pairs)
        self._sl_g = slice(i0, i0 + n)
        self._sl_J = slice(i0 + n, i0 + n + n * len(ends))
        self._J_shape = (n, len(ends))
        self._v = np.zeros(nv, complex)
        self._v[0] = 1.0
        ws = w[order]
        self._e = e[order]
        self._theta0 = (anc @ a)[order]
        self._anc_w = anc[np.ix_(order, order)] * ws
        # the Hessian is linear in Im g: H_ij = -w_i Im g_j (i is j or an ancestor of j)
        upper = -ws[:, None] * anc[np.ix_(order, order)].T
        Mh = np.zeros((n, n, n))
        for i in range(n):
            for j in range(n):
                Mh[i, j, j] += upper[i, j]
                if i != j:
                    Mh[i, j, i] += upper[j, i]
        self._Mh = Mh.reshape(n * n, n)
        kq = np.asarray(joint_stiffness, float)[order]
        self._springs_on_joints = bool(np.any(kq != 0) or np.any(joint_force0 != 0))
        self._kq = kq
        self._f0 = np.asarray(joint_force0, float)[order]
        self._kdiag = np.diag(kq)
        vo = v_of(output)
        self._out_s = int(self.inverse_order[vo]) if vo >= 0 else -1
        self._out_angle = float(output.angle)
        self.output_rate = (w * mask(output))[order]
        self.pose = pose

    def solver_terms(self, qs: np.ndarray, lam: np.ndarray):
        """The KKT terms in the solver's order at ``qs = q[order]`` and ``lam``.

        ``lam`` must be a contiguous float array (2 values per closure, then one per
        weld). Returns ``g`` (complex: ``grad L = g.real``), the Hessian ``H``, ``phi``,
        the transposed
        closure Jacobian (n x m), the output point ``po`` (complex), its Jacobian
        ``Jo`` (complex, n), its frame angle and the positions of the points (output,
        centres of mass, named points). Every array is new.
        """
        n = self.n
        theta = self._theta0 + self._anc_w @ qs
        v = self._v.copy()
        rot = np.exp(1j * theta, out=v[1 : n + 1])
        re = np.multiply(rot, self._e, out=v[n + 1 : 2 * n + 1])
        np.multiply(re, qs, out=v[2 * n + 1 :])
        X = self._G @ v
        JT = X[self._sl_J].reshape(self._J_shape)
        nw = self._nw
        lam_p = lam[: lam.size - nw] if nw else lam
        if self.frame_springs:
            loads = np.concatenate((lam_p.view(complex), self._spring_tension(X[self._sl_d])))
        else:
            loads = lam_p.view(complex)
        g = X[self._sl_g] + JT[:, :-1] @ np.conj(loads)
        if nw:  # the orientation rows of welds: linear, no Hessian
            g += self._AT @ lam[lam.size - nw :]
        H = (self._Mh @ g.imag).reshape(n, n)
        if self._springs_on_joints:
            g += self._kq * qs + self._f0
            H += self._kdiag
        if self.frame_springs:
            H += self._spring_hessian(X[self._sl_d], JT)
        P = X[self._sl_P]
        angle = (theta[self._out_s] if self._out_s >= 0 else 0.0) + self._out_angle
        nc = self._nc
        phi, Jt = X[self._sl_phi].view(float), JT[:, :nc].view(float)
        if nw:
            a = self._A @ qs + self._d
            phi = np.concatenate((phi, (a + math.pi) % (2 * math.pi) - math.pi))
            Jt = np.hstack((Jt, self._AT))
        return g, H, phi, Jt, P[0], JT[:, -1], angle, P

    def _spring_tension(self, d: np.ndarray) -> np.ndarray:
        """The loads ``T u`` on the first point of each frame spring (complex)."""
        out = np.empty(len(self.frame_springs), complex)
        for k, s in enumerate(self.frame_springs):
            dv = d[self._nc + k]
            length = abs(dv)
            if length < 1e-12:
                raise ModelError(f"linear spring {s.name!r} has zero length")
            out[k] = s.stiffness * (length - s.free_length) * dv / length
        return out

    def _spring_hessian(self, d: np.ndarray, JT: np.ndarray) -> np.ndarray:
        """``k grad l grad l^T + T/l n n^T`` of the frame springs (the tension's part
        through the point Hessians is in ``g``)."""
        extra = np.zeros((self.n, self.n))
        for k, s in enumerate(self.frame_springs):
            dv = d[self._nc + k]
            length = abs(dv)
            u = dv / length
            tension = s.stiffness * (length - s.free_length)
            Js = JT[:, self._nc + k]
            grad_l = (np.conj(u) * Js).real
            normal = (np.conj(1j * u) * Js).real  # the component across the spring
            extra += s.stiffness * np.outer(grad_l, grad_l)
            extra += tension / length * np.outer(normal, normal)
        return extra

    def output_value(self, po: complex, angle: float) -> np.ndarray:
        """The output ``y``: ``(x, z)`` or ``(x, z, phi)`` from :meth:`solver_terms`."""
        if self.pose:
            return np.array([po.real, po.imag, math.atan2(math.sin(angle), math.cos(angle))])
        return np.array([po.real, po.imag])

    def output_terms(self, po: complex, Jo: np.ndarray, angle: float):
        """The output ``y`` and ``dy/dq`` (solver order) from :meth:`solver_terms`."""
        y = self.output_value(po, angle)
        if self.pose:
            return y, np.array([Jo.real, Jo.imag, self.output_rate])
        return y, np.array([Jo.real, Jo.imag])

    def to_tree(self, terms):
        """``grad L, Hess L, phi, J (m x n), y, dy/dq, positions`` in the tree's order."""
        g, H, phi, Jt, po, Jo, angle, P = terms
        inv = self.inverse_order
        y, F = self.output_terms(po, Jo, angle)
        return (
            g.real[inv],
            H[np.ix_(inv, inv)],
            phi.copy(),
            Jt[inv].T.copy(),
            y,
            F[:, inv],
            P.copy(),
        )

    def kkt_terms(self, q: np.ndarray, lam: np.ndarray):
        """:meth:`to_tree` of :meth:`solver_terms` at tree coordinates ``q``."""
        return self.to_tree(self.solver_terms(q[self.order], lam))
