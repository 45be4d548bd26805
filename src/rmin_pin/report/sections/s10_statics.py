"""Report section: geometrico-static model (Sec. 3.1.1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rmin_pin.core.loading import load
from rmin_pin.report.builder import ReportSettings, Section, fmt, section
from rmin_pin.statics.equilibrium import forward_geometrico_static


@section("statics")
def statics_section(out: Path, settings: ReportSettings) -> Section:
    """Geometrico-static model (Sec. 3.1.1) at the reference motor angles."""
    qa = np.array([-2.2532, -0.8884])
    rows = [
        "| robot | qd [rad] | p [m] | motor torques [N m] | Z^T H Z eigenvalues | stable |",
        "|---|---|---|---|---|---|",
    ]
    for name in ("rmin", "rmin_plus", "fivebar"):
        eq = forward_geometrico_static(load(name), qa)
        rows.append(
            f"| {name} | {fmt(eq.qd)} | {fmt(eq.p)} | {fmt(eq.motor_torques, 3)} | "
            f"{fmt(eq.reduced_hessian_eigenvalues, 3)} | {eq.stable} |"
        )
    md = (
        f"Equilibria of the forward geometrico-static model (Eq. 4) at qa = {fmt(qa)} rad. "
        "Paper (Sec. 2.1, Fig. 2(a)): with gravity only, O_i2, O_i3 and P are close to "
        "aligned (q_i3 small), so R-Min sits close to the five-bar; a stiffer spring "
        "(R-Min+) aligns the distal links more and needs larger motor torques.\n\n"
        + "\n".join(rows)
    )
    return Section("Geometrico-static model", md)
