"""The convertor's compiled functions (:data:`FUNCTIONS`), from wherever they load fastest.

:func:`convertor` takes them from the native image (:mod:`.native_image`: numba's own machine
code for them, loaded without importing numba) when one matches this installation and the fast
start is allowed (:mod:`.versions`), else from numba, which compiles or loads them from its
cache, and then writes the image for the next start. Either way the code is the same machine
code behind the same ctypes calls (:mod:`alpc.solver.entry_points`), so results do not depend on
where it came from (tests/integration/test_native_image.py compares the two bit for bit).
"""
from __future__ import annotations

import functools

from alpc.solver.entry_points import Compiled

FUNCTIONS = ("rhs", "root", "advance", "signals", "linsys", "lsetup", "lsolve", "lgettype")


@functools.lru_cache(maxsize=1)
def convertor() -> Compiled:
    """The convertor's entry points, loaded once per process (SUNDIALS first: they call CVode)."""
    from alpc.solver import sundials
    from alpc.solver.startup import native_image

    sundials.libraries()
    addresses = native_image.load(FUNCTIONS)
    if addresses is not None:
        return Compiled(*(addresses[name] for name in FUNCTIONS), origin="native image")
    from alpc.solver import callbacks

    functions = {name: getattr(callbacks, name) for name in FUNCTIONS}
    native_image.save(functions)  # for the next start; never fails the run
    return Compiled(*(functions[name].address for name in FUNCTIONS), origin="numba")
