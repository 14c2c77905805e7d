"""Where numba keeps the workbench's compiled code, keyed on what, and what happens when the
cache breaks.

numba checks a cached function against its *own* source file only: a compiled function that
calls into another module (the simulator loop calling the plant and the controllers) would
keep old machine code after that other module changed. The cache folder is therefore keyed by
a hash of the sources of every *compiled* module of the package (the files that use numba), so
any change to compiled code selects a fresh folder, while editing a docstring of a pure-Python
module (``metrics``, ``cli``, ...) keeps the cache.

Location: ``$WORKBENCH_CACHE_DIR/<hash>`` if that variable is set, else
``$NUMBA_CACHE_DIR/<hash>``, else ``~/.cache/workbench-numba/<hash>`` (``$XDG_CACHE_HOME`` is
respected). ``WORKBENCH_CACHE_DIR=off`` runs without an on-disk cache (every new process then
compiles again: about 9 s for a first run on 2 cores).

Faults are survived, each with one :class:`CacheWarning`:

* a location that cannot be created or written: the workbench runs without an on-disk cache;
* a corrupt cache (a truncated or unreadable file, e.g. after a crash or a full disk): the
  folder is emptied and rebuilt on first use;
* a data file that parses but is not the one numba wrote for that function (replaced by
  another valid pickle, or two files swapped): every data file is written with a checksum
  file beside it (``.nbc.sum``: the SHA-256 of its bytes and of the function's cache key),
  checked before numba unpickles it; one that fails is compiled afresh and rewritten. An index
  that does not unpickle is treated as empty likewise.

The four most recently used cache folders are kept; older ones are removed.
"""
from __future__ import annotations

import hashlib
import io
import os
import pickletools
import shutil
import tempfile
import warnings
from pathlib import Path

__all__ = ["configure", "CacheWarning", "cache_enabled", "cache_dir", "COMPILED_MARKERS",
           "SUM_SUFFIX"]

#: A package file is a compiled module when its source contains one of these.
COMPILED_MARKERS = (b"import numba", b"from numba", b"_jit import", b"from ._jit",
                    b"from .._jit")
_OFF = {"off", "none", "0", "false", "no"}
_KEEP = 4

_state = {"enabled": False, "dir": None, "checked": False}
#: Suffix of the checksum file written beside every cached data file.
SUM_SUFFIX = ".sum"


class CacheWarning(UserWarning):
    """The compiled-code cache could not be used as it was (see :mod:`workbench._numba_cache`)."""


def cache_enabled() -> bool:
    """True when compiled functions are cached on disk."""
    return bool(_state["enabled"])


def cache_dir() -> str | None:
    """The cache folder in use, or None without an on-disk cache."""
    return _state["dir"]


def _package_root() -> Path:
    return Path(__file__).resolve().parent


def sources_hash(root: Path | None = None) -> str:
    """Hash of the compiled modules' sources (relative path and bytes of each)."""
    root = _package_root() if root is None else Path(root)
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        data = f.read_bytes()
        if any(m in data for m in COMPILED_MARKERS):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(data)
    return h.hexdigest()[:16]


def _base() -> tuple[Path | None, str]:
    """(base folder or None for off, what chose it)."""
    env = os.environ.get("WORKBENCH_CACHE_DIR")
    if env is not None and env.strip():
        if env.strip().lower() in _OFF:
            return None, "WORKBENCH_CACHE_DIR"
        return Path(env).expanduser(), "WORKBENCH_CACHE_DIR"
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env).expanduser(), "NUMBA_CACHE_DIR"
    xdg = os.environ.get("XDG_CACHE_HOME")
    root = Path(xdg) if xdg else Path.home() / ".cache"
    return root / "workbench-numba", "default"


def _writable(path: Path) -> str | None:
    """None if `path` (a folder) can be created and written, else the reason."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path, prefix=".probe.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


def _corrupt_file(path: Path) -> str | None:
    """None if every cache file under `path` parses as complete pickles, else the first bad
    file. numba stores an index (``.nbi``: a version pickle, then the index pickle) and one
    data file per compiled signature (``.nbc``); a truncated or unreadable one makes numba
    raise deep inside a call, so they are checked here, without unpickling (no code runs)."""
    try:
        files = sorted(p for p in path.rglob("*") if p.suffix in (".nbi", ".nbc"))
    except OSError as exc:
        return f"{path} ({exc.strerror})"
    for f in files:
        try:
            data = f.read_bytes()
            buf = io.BytesIO(data)
            if not data:
                raise ValueError("empty")
            while buf.tell() < len(data):
                for _ in pickletools.genops(buf):
                    pass
        except Exception:  # noqa: BLE001 - any failure to read or parse means corrupt
            return str(f)
    return None


def _prune(root: Path, keep: Path) -> None:
    """Remove all but the most recently used cache folders (never `keep`)."""
    try:
        dirs = sorted((d for d in root.iterdir() if d.is_dir() and d != keep
                       and len(d.name) == 16), key=lambda d: d.stat().st_mtime, reverse=True)
    except OSError:
        return
    for d in dirs[_KEEP - 1:]:
        shutil.rmtree(d, ignore_errors=True)


def configure() -> str | None:
    """Choose the cache folder and check it; returns it (None: no on-disk cache).

    Called once by ``import workbench``, before any compiled function is defined."""
    import numba
    base, source = _base()
    if base is None:
        _state.update(enabled=False, dir=None)
        return None
    path = base / sources_hash()
    reason = _writable(path)
    if reason is not None:
        warnings.warn(f"workbench: cannot write the compiled-code cache at {path} ({reason}); "
                      "running without an on-disk cache (each new process compiles again). "
                      "Set WORKBENCH_CACHE_DIR to a writable folder.", CacheWarning,
                      stacklevel=3)
        _state.update(enabled=False, dir=None)
        return None
    bad = _corrupt_file(path)
    if bad is not None:
        warnings.warn(f"workbench: the compiled-code cache was corrupt ({bad}); it is rebuilt "
                      f"in {path}", CacheWarning, stacklevel=3)
        shutil.rmtree(path, ignore_errors=True)
        reason = _writable(path)
        if reason is not None:
            _state.update(enabled=False, dir=None)
            return None
    numba.config.CACHE_DIR = str(path)
    _state.update(enabled=True, dir=str(path))
    _install_checks()
    if source != "NUMBA_CACHE_DIR":
        _prune(path.parent, keep=path)
    return str(path)


# ------------------------------------------------------------------------------ checksums
def _ours(cache_file) -> bool:
    d = _state["dir"]
    return d is not None and os.path.abspath(str(cache_file._cache_path)).startswith(d)


def _digest(data: bytes, key) -> str:
    return (hashlib.sha256(data).hexdigest() + " "
            + hashlib.sha256(repr(key).encode()).hexdigest())


def _install_checks() -> None:
    """Wrap numba's cache file (``IndexDataCacheFile``) so that, in this package's cache
    folder, every data file gets a checksum file when saved and is checked against it before
    it is unpickled (module notes). Installed once per process."""
    if _state["checked"]:
        return
    from numba.core import caching
    cls = caching.IndexDataCacheFile
    save, load_index = cls.save, cls._load_index

    def checked_load_index(self):
        try:
            return load_index(self)
        except Exception:       # noqa: BLE001 - any unreadable index: start it afresh
            if not _ours(self):
                raise
            warnings.warn(f"workbench: the compiled-code cache index {self._index_path} "
                          "does not read; its functions are compiled afresh", CacheWarning,
                          stacklevel=2)
            return {}

    def checked_save(self, key, data):
        save(self, key, data)
        if not _ours(self):
            return
        name = load_index(self).get(key)
        if name is None:
            return
        path = self._data_path(name)
        try:
            with open(path, "rb") as fh:
                digest = _digest(fh.read(), key)
            fd, tmp = tempfile.mkstemp(dir=self._cache_path, prefix=".sum.")
            with os.fdopen(fd, "w") as fh:
                fh.write(digest)
            os.replace(tmp, path + SUM_SUFFIX)
        except OSError:
            pass                  # no checksum: the file is compiled afresh next time

    def checked_load(self, key):
        if not _ours(self):
            return load(self, key)
        name = self._load_index().get(key)
        if name is None:
            return None
        path = self._data_path(name)
        try:
            with open(path, "rb") as fh:
                data = fh.read()
            with open(path + SUM_SUFFIX) as fh:
                want = fh.read().strip()
        except OSError:
            return None           # no file, or written before checksums: compile afresh
        if _digest(data, key) != want:
            warnings.warn(f"workbench: the compiled-code cache file {path} is not the one "
                          "written for its function (replaced or swapped); it is compiled "
                          "afresh", CacheWarning, stacklevel=2)
            return None
        import pickle
        try:
            return pickle.loads(data)
        except Exception:     # noqa: BLE001 - unreadable despite its checksum
            return None

    load = cls.load
    cls._load_index = checked_load_index
    cls.save = checked_save
    cls.load = checked_load
    _state["checked"] = True
