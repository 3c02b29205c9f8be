"""The convertor's compiled functions as calls over their C entry points: ``rhs`` and ``root``
(CVODE's callbacks, as addresses), ``advance`` (the output loop that calls CVode) and ``signals``
(the model at the stored samples), all in :mod:`alpc.solver.callbacks`. The same ctypes calls
serve numba's functions and the native image's (:mod:`alpc.solver.startup.compiled` picks the origin).
"""
from __future__ import annotations

import ctypes

import numpy as np

from alpc.model import layout as L


_vp, _i64 = ctypes.c_void_p, ctypes.c_int64
# the C signatures of callbacks.advance_signature and callbacks.signals_signature (pointers as addresses)
_ADVANCE = ctypes.CFUNCTYPE(ctypes.c_int, _vp, _vp, _vp, _vp, _i64, _vp, _vp, _i64, _vp, _vp, _vp, _vp)
_SIGNALS = ctypes.CFUNCTYPE(None, _i64, _vp, _vp, _i64, _vp, _vp, _vp, _vp, _vp, _vp)
# the buffer sizes the compiled functions assume, declared here (without numba) for both sides:
N_BUFFER = L.N_PARAMS + L.N_SIGNALS  # CVODE's user data: the packed parameters, then signal scratch
SIGNALS_SCRATCH = L.N_PARAMS + L.N_STATES + L.N_QUAD  # ``signals``: parameters, derivatives, integrands


def _address(array: np.ndarray, name: str) -> int:
    """The data address of a C-contiguous float64 array: the compiled code reads raw memory, so
    anything else would be read wrongly rather than fail."""
    if array.dtype != np.float64 or not array.flags.c_contiguous:
        raise TypeError(f"{name} must be a C-contiguous float64 array (got {array.dtype}, "
                        f"contiguous = {array.flags.c_contiguous})")
    return array.ctypes.data


class Compiled:
    """The entry points: ``rhs`` and ``root`` as addresses for CVODE, ``advance`` and
    ``signals`` as Python calls, ``newton`` the addresses of the structured Newton solver's
    ``linsys``, ``setup``, ``solve`` and ``gettype``; ``origin`` is "native image" or "numba"."""

    def __init__(self, rhs: int, root: int, advance: int, signals: int, linsys: int = 0, lsetup: int = 0,
                 lsolve: int = 0, lgettype: int = 0, origin: str = ""):
        self.rhs, self.root, self.origin = rhs, root, origin
        self._advance, self._signals = _ADVANCE(advance), _SIGNALS(signals)
        #: the structured Newton solver's linear-system function and linear solver (solver.structured)
        self.newton = (linsys, lsetup, lsolve, lgettype)

    def __repr__(self) -> str:
        return f"<compiled convertor from the {self.origin}>"

    def advance(self, mem: int, y: int, t_return: np.ndarray, t_out: np.ndarray, k: int, Y: np.ndarray,
                direction: np.ndarray, previous: np.ndarray, switched: np.ndarray,
                modes: np.ndarray) -> tuple[int, int]:
        """CVode to each of ``t_out[k:]``, storing into the rows of ``Y`` (its width is the number
        of states stored) and the mode arrays, read from ``modes`` (the model's four mode slots,
        a view into its buffer); returns (flag, next k)."""
        if modes.shape != (4,):
            raise ValueError(f"advance: modes must be the 4 mode slots, not an array of shape {modes.shape}")
        k_io = np.array([k], dtype=np.int64)
        flag = self._advance(
            mem, y, _address(t_return, "t_return"), _address(t_out, "t_out"), len(t_out), k_io.ctypes.data,
            _address(Y, "Y"), Y.shape[1], _address(direction, "direction"), _address(previous, "previous"),
            _address(switched, "switched"), _address(modes, "modes"))
        return flag, int(k_io[0])

    def signals(self, t, y, P, direction, previous, switched) -> np.ndarray:
        """The derived signals (layout.SIGNALS, SI) at each sample: an array (len(t), N_SIGNALS)."""
        t, y, P = (np.ascontiguousarray(a, dtype=np.float64) for a in (t, y, P))
        direction, previous, switched = (np.ascontiguousarray(a, dtype=np.float64)
                                         for a in (direction, previous, switched))
        n = len(t)
        if y.shape[0] != n or P.shape[0] < L.N_PARAMS:
            raise ValueError(f"signals: {n} times but states of shape {y.shape} and {P.shape[0]} parameters")
        out = np.empty((n, L.N_SIGNALS))
        scratch = np.empty(SIGNALS_SCRATCH)
        self._signals(n, _address(t, "t"), _address(y, "y"), y.shape[1], _address(P, "P"),
                                       _address(direction, "direction"), _address(previous, "previous"),
                                       _address(switched, "switched"), scratch.ctypes.data, out.ctypes.data)
        return out


