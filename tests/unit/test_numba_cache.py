"""The numba cache guard (alpc.numba_cache): numba keys a cache on the function's own file, so
a change in a callee's file must drop the callers' caches. Oracle: files on disk before/after."""
from alpc import numba_cache


def test_changed_sources_drop_cache_files_and_unchanged_keep_them(tmp_path, monkeypatch):
    source = tmp_path / "model.py"
    source.write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    stale = [cache / "model.evaluate-10.py311.nbi", cache / "model.evaluate-10.py311.1.nbc"]
    other = cache / "unrelated.f-1.py311.nbi"
    for f in [*stale, other]:
        f.write_text("cached")
    monkeypatch.setattr(numba_cache, "_compiled_sources", lambda: [source])
    monkeypatch.setattr(numba_cache, "_DIGEST", {})  # the process's digest (the native image's key) is left as it was
    monkeypatch.setattr(numba_cache, "_stamp_paths", lambda: [tmp_path / "ro" / "stamp", tmp_path / "stamp"])
    (tmp_path / "ro").write_text("a file, so the first stamp folder cannot be made (read-only install)")

    numba_cache.refresh_stale_caches()  # no stamp yet: treated as changed
    assert not any(f.exists() for f in stale) and other.exists()
    assert (tmp_path / "stamp").exists()  # recorded in the fallback place
    for f in stale:
        f.write_text("fresh")
    numba_cache.refresh_stale_caches()  # nothing changed: caches kept
    assert all(f.exists() for f in stale)
    source.write_text("x = 2\n")
    numba_cache.refresh_stale_caches()  # a source changed: its caches go
    assert not any(f.exists() for f in stale) and other.exists()
