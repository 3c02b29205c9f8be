"""Keep numba's on-disk cache honest.

numba keys a cached function on the content of its own source file only, so a cached caller
(the CVODE callbacks, the model) keeps stale machine code when a function it calls, or a layout
constant it folded in, changes in another file; and pip leaves old cache files behind on an
upgrade. This guard hashes the sources of all compiled code and, when the hash differs from the
one recorded, deletes the cache files of those modules so numba compiles them afresh.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
_STAMP = _ROOT / "model" / "__pycache__" / "numba-sources.sha256"


def _stamp_paths() -> list[Path]:
    """Where the sources' hash is recorded: beside the package, or (read-only install) in the
    user's cache folder, keyed by the package's location."""
    import os

    home = Path(os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    key = hashlib.sha256(str(_ROOT).encode()).hexdigest()[:16]
    return [_STAMP, home / "alpc" / f"numba-sources-{key}.sha256"]


def _compiled_sources() -> list[Path]:
    return sorted([*_ROOT.glob("physics/*.py"), *_ROOT.glob("model/*.py"), *_ROOT.glob("solver/*.py"),
                   _ROOT / "simulation.py"])


def _cache_dirs(source: Path) -> set[Path]:
    """Where numba may keep the cache of functions in ``source``: next to it, or in
    NUMBA_CACHE_DIR, or in the user-wide cache when the package folder is read-only."""
    dirs = {source.parent / "__pycache__"}
    try:
        from numba.core import caching

        def probe():
            pass

        for name in ("UserProvidedCacheLocator", "_UserProvidedCacheLocator", "UserWideCacheLocator",
                     "_UserWideCacheLocator"):
            locator_class = getattr(caching, name, None)
            locator = locator_class.from_function(probe, str(source)) if locator_class else None
            if locator is not None:
                dirs.add(Path(locator.get_cache_path()))
    except Exception:  # a numba without these locators: the in-tree folder is still cleaned
        pass
    return dirs


_DIGEST: dict = {}


def sources_digest(fresh: bool = False) -> str:
    """The hash of the sources of all compiled code (read once per process unless ``fresh``)."""
    if fresh or "sources" not in _DIGEST:
        _DIGEST["sources"] = hashlib.sha256(b"".join(f.read_bytes() for f in _compiled_sources())).hexdigest()
    return _DIGEST["sources"]


def refresh_stale_caches() -> None:
    """Drop the compiled modules' cache files when any of their sources changed (one hash when not)."""
    files = _compiled_sources()
    digest = sources_digest(fresh=True)
    stamps = _stamp_paths()
    for stamp in stamps:
        try:
            if stamp.exists() and stamp.read_text().strip() == digest:
                return
        except OSError:
            pass
    for source in files:
        for folder in _cache_dirs(source):
            for stale in [*folder.glob(f"{source.stem}.*.nbi"), *folder.glob(f"{source.stem}.*.nbc")]:
                try:
                    stale.unlink()
                except OSError:
                    pass
    for stamp in stamps:
        try:
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.write_text(digest)
            return
        except OSError:  # read-only install: try the user's cache folder
            continue
