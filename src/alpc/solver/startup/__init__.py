"""Start-up: where the convertor's compiled code comes from, fenced to tested numba releases.

- :mod:`.compiled` picks the origin of the convertor's compiled functions (the native image, else numba);
- :mod:`.native_image` keeps numba's machine code for them in one file and loads it without numba;
- :mod:`.cached_loads` loads alpc's functions from numba's cache without numba's compiler set-up;
- :mod:`.versions` is the allow-list of numba and llvmlite releases the last two are used with.

Outside the allow-list, or when a file or a load fails, alpc takes numba's own path and says so in
one ``alpc: note:`` line (:func:`alpc.caches.notice`). The calls over the compiled functions'
C entry points stay in :mod:`alpc.solver.entry_points`, whatever the origin. Where the on-disk
files live and how they are checked is :mod:`alpc.caches`; the guard over numba's own cache
files is :mod:`alpc.numba_cache` (run by ``import alpc``, so it sits below every package).
"""
