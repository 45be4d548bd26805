"""Figure of a mechanism's stiffness and effective mass at a contact point.

Three panels: the mechanism drawn at the contact pose with the stiffness ellipse (the
image of the unit circle by Kc, :func:`rmin_pin.viz.plots_stiffness.draw_stiffness_ellipse`)
and the mass ellipse (the image by ``Lambda = (Jg M^-1 Jg^T)^-1``) at the point and the
IFMD axis n; then the polar plots of ``k(n) = 1 / (n^T C n)`` [N/m] and of
``m_eff(n) = 1 / (n^T Lambda^-1 n)`` [kg] over the directions, n marked.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.safety.mechanism_contact import MechanismContact
from rmin_pin.viz.plots_common import save_figure
from rmin_pin.viz.plots_stiffness import draw_stiffness_ellipse

__all__ = ["draw_mechanism", "mechanism_stiffness_figure"]


def draw_mechanism(ax, mm: MechanismModel, q: np.ndarray, color: str = "0.25") -> np.ndarray:
    """The opened tree at ``q`` as segments joint to joint (and joint to its fixed
    frames), the closures as rings; returns the drawn points (k x 2) [m].

    A prismatic joint on the world or on another prismatic joint (a slider giving a
    body its x or z) is not drawn: it is a coordinate, not a part.
    """
    model, data = mm.model, mm.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    xz = [data.oMi[j].translation[[0, 2]] for j in range(model.njoints)]
    virtual = {0}
    for j in range(1, model.njoints):
        v = model.joints[j].idx_v
        if not mm.revolute[v] and model.parents[j] in virtual:
            virtual.add(j)
    drawn = []
    for j in range(1, model.njoints):
        p = model.parents[j]
        if j in virtual:
            continue
        a, b = xz[p], xz[j]
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=color, lw=2, solid_capstyle="round")
        ax.plot(*b, "o", color=color, ms=4, mfc="white")
        if p == 0:
            ax.plot(*b, "^", color="k", ms=8)
        drawn += [a, b]
    for f in model.frames:
        if f.type == pin.FrameType.BODY or f.parentJoint in virtual:
            continue
        fid = model.getFrameId(f.name)
        a, b = xz[f.parentJoint], data.oMf[fid].translation[[0, 2]]
        if float(np.hypot(*(b - a))) > 1e-9:
            ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=color, lw=2)
            drawn.append(b)
    mm.kinematics(q)
    for ca, _ in mm.closure_points:
        ax.plot(*mm.position(ca), "o", color=color, ms=6, mfc="none")
    return np.array(drawn) if drawn else np.zeros((1, 2))


def _polar(ax, values: np.ndarray, t: np.ndarray, theta: float, label: str, unit: str) -> None:
    finite = np.where(np.isfinite(values), values, np.nan)
    ax.plot(t, finite, "-", lw=1.8)
    r = float(np.interp(theta % (2 * math.pi), t, finite))
    ax.plot([theta, theta], [0.0, r], "r-", lw=1.5)
    ax.plot(theta, r, "ro", ms=5)
    ax.set_title(f"{label}\nalong n: {r:.4g} {unit}", fontsize=9)
    ax.set_rlim(0.0, 1.05 * float(np.nanmax(finite)))
    ax.tick_params(labelsize=7)


def mechanism_stiffness_figure(
    mm: MechanismModel, q: np.ndarray, c: MechanismContact, path: str | Path | None = None
) -> Figure:
    """The three panels of the module docstring for one contact ``c`` at tree ``q``."""
    fig = plt.figure(figsize=(13.0, 4.6))
    ax = fig.add_subplot(1, 3, 1)
    pts = draw_mechanism(ax, mm, q)
    span = float(max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]), 0.1))
    size = 0.22 * span
    st, em = c.stiffness, c.effective_mass
    kmax = float(np.linalg.eigvalsh(st.matrix)[-1])
    draw_stiffness_ellipse(
        ax, c.position, st.matrix, size / kmax, "tab:blue", f"Kc (kr = {c.kr:.4g} N/m)"
    )
    w = np.linalg.eigvalsh(em.inverse_inertia)
    if w[0] > 1e-12 * max(w[-1], 1e-300):
        lam = np.linalg.inv(em.inverse_inertia)
        m_label = f"mass ellipse (m_eff = {c.m_eff:.4g} kg)"
        draw_stiffness_ellipse(ax, c.position, lam, size / float(1.0 / w[0]), "tab:orange", m_label)
    n = np.array([math.cos(c.theta), math.sin(c.theta)])
    tail = c.position - 1.3 * size * n
    arrow = {"arrowstyle": "->", "color": "r"}
    xy, xytext = (float(c.position[0]), float(c.position[1])), (float(tail[0]), float(tail[1]))
    ax.annotate("n", xy=xy, xytext=xytext, fontsize=8, arrowprops=arrow)
    ax.plot(*c.position, "r*", ms=10)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(fontsize=7, loc="best")
    title = f"{mm.name}" + (f" {c.config}" if c.config else "")
    ax.set_title(f"{title} at {c.point} {np.round(c.position, 3).tolist()} m", fontsize=9)
    t = np.linspace(0.0, 2 * math.pi, 361)
    u = np.vstack([np.cos(t), np.sin(t)])
    k = 1.0 / np.einsum("ik,ij,jk->k", u, st.compliance, u)
    m = np.array([em.along(u[:, i]) for i in range(t.size)])
    _polar(fig.add_subplot(1, 3, 2, projection="polar"), k, t, c.theta, "k(n) [N/m]", "N/m")
    _polar(fig.add_subplot(1, 3, 3, projection="polar"), m, t, c.theta, "m_eff(n) [kg]", "kg")
    rot = st.rotational
    extra = "" if rot is None else f"; rotational {rot:.4g} N m/rad"
    if em.rotational_mass is not None:
        extra += f", I_eff {em.rotational_mass:.4g} kg m^2"
    fig.suptitle(
        f"Stiffness (Appendix C) and effective mass (motors free) at {c.point}, "
        f"n at {math.degrees(c.theta):.1f} deg{extra}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.92))
    return save_figure(fig, path)
