"""When the compiled kernels (numba) run: once their start-up has paid for itself.

Two hot loops have a compiled kernel beside a Python form of the same arithmetic: the
KKT assembly of Eq. (4) (:mod:`rmin_pin.statics.kkt_kernel`, bit for bit the Python
form :meth:`rmin_pin.statics.kkt.PlanarKKT.evaluate_python`) and the foam contact
(:mod:`rmin_pin.impact.contact.strip_kernel`, the Python and numpy form of
:class:`rmin_pin.impact.contact.model.FoamContact`; the peaks agree to 1e-12). A kernel
saves ~15 us a KKT evaluation and ~150 us a contact evaluation, but the first kernel a
process runs costs numba's start-up: its import, its CPU target (which imports
``scipy.linalg`` for BLAS) and the cached machine code, :data:`START_UP` on one core,
more than one impact's ~1,500 contact evaluations save (issue 27: the whole
``rmin-pin impact`` process).

So a process runs the Python forms while what they have cost beyond the kernels (the
``extra`` of each call, summed) is below :data:`START_UP`, then the kernels for good (the
ski-rental rule: never more than twice the better choice in hindsight); at once if numba
is already imported (its start-up paid). ``RMIN_PIN_COMPILED=1`` runs the kernels from
the first call, ``0`` never (the Python forms); unset or ``auto``, the rule.
"""

from __future__ import annotations

import os
import sys

from rmin_pin.errors import InputError

__all__ = ["START_UP", "KKT_EXTRA", "CONTACT_EXTRA", "use_compiled", "set_mode", "mode"]

START_UP = 0.4  #: [s] numba's start-up in a process on one core (cached kernels)
KKT_EXTRA = 15e-6  #: [s] what the Python KKT assembly costs beyond its kernel, a call
CONTACT_EXTRA = 150e-6  #: [s] what the Python foam contact costs beyond its kernel, a call
_MODES = {"1": "on", "0": "off", "auto": "auto", "": "auto"}

_mode: str | None = None  # "on", "off", "auto"; None: read RMIN_PIN_COMPILED first
_spent = 0.0  # [s] the Python forms' extra cost so far (auto)
_compiled = False  # auto: the kernels are on for good


def mode() -> str:
    """The mode: ``"on"``, ``"off"`` or ``"auto"`` (from ``RMIN_PIN_COMPILED`` unless set)."""
    global _mode
    if _mode is None:
        text = os.environ.get("RMIN_PIN_COMPILED", "auto").strip().lower()
        if text not in _MODES:
            raise InputError(f"RMIN_PIN_COMPILED={text!r}: expected 1, 0 or auto")
        _mode = _MODES[text]
    return _mode


def set_mode(value: str) -> None:
    """Set the mode (``"on"``, ``"off"``, ``"auto"``) for this process; ``"auto"`` starts
    the sum of the Python forms' cost afresh."""
    global _mode, _spent, _compiled
    if value not in ("on", "off", "auto"):
        raise InputError(f"compiled kernels: mode {value!r}, expected 'on', 'off' or 'auto'")
    _mode, _spent, _compiled = value, 0.0, False


def use_compiled(extra: float) -> bool:
    """Whether a call runs its kernel; ``extra`` [s] is what its Python form costs beyond
    the kernel (counted when the answer is no)."""
    global _spent, _compiled
    if _compiled:
        return True
    m = _mode if _mode is not None else mode()
    if m != "auto":
        return m == "on"
    if "numba" in sys.modules or _spent >= START_UP:
        _compiled = True
        return True
    _spent += extra
    return False
