"""Visualisation: the meshcat viewer, its backends, a headless browser for
screenshots, and the matplotlib figures of the report.

Modules: :mod:`~rmin_pin.viz.viewer` (:class:`RobotViewer`, the R-Min family) and
:mod:`~rmin_pin.viz.mechanism_viewer` (:class:`MechanismViewer`, any planar mechanism:
:mod:`~rmin_pin.viz.mechanism_scene`), both :mod:`~rmin_pin.viz.scene_viewer`, built on
:mod:`~rmin_pin.viz.scene` (camera, URDF visuals), :mod:`~rmin_pin.viz.overlays`
(polylines, ellipses, the IFMD, markers) and :mod:`~rmin_pin.viz.animation`
(trajectories as clips); :mod:`~rmin_pin.viz.sliders` (:func:`motor_sliders`, notebook
sliders); :mod:`~rmin_pin.viz.meshcat_backends` (loopback server, offline window);
:mod:`~rmin_pin.viz.browser` (headless Chromium screenshots); ``plots_*`` (figures).

The names below are imported on first use, so ``import rmin_pin.viz`` imports neither
meshcat nor matplotlib.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rmin_pin.viz.browser import find_chromium, screenshot
    from rmin_pin.viz.mechanism_viewer import MechanismViewer
    from rmin_pin.viz.meshcat_backends import LocalServer, OfflineWindow, start_local_server
    from rmin_pin.viz.sliders import motor_sliders
    from rmin_pin.viz.viewer import RobotViewer

#: Module of each public name (imported by :func:`__getattr__` when first asked for).
_EXPORTS = {
    "LocalServer": "rmin_pin.viz.meshcat_backends",
    "MechanismViewer": "rmin_pin.viz.mechanism_viewer",
    "OfflineWindow": "rmin_pin.viz.meshcat_backends",
    "RobotViewer": "rmin_pin.viz.viewer",
    "find_chromium": "rmin_pin.viz.browser",
    "motor_sliders": "rmin_pin.viz.sliders",
    "screenshot": "rmin_pin.viz.browser",
    "start_local_server": "rmin_pin.viz.meshcat_backends",
}

__all__ = [
    "LocalServer",
    "MechanismViewer",
    "OfflineWindow",
    "RobotViewer",
    "find_chromium",
    "motor_sliders",
    "screenshot",
    "start_local_server",
]


def __getattr__(name: str):
    """Import a public name of the subpackage on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
