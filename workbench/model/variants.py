"""Generated model modules for combinations of model options (:class:`workbench.ModelOptions`).

The base model is :mod:`workbench._generated`, committed and checked for freshness by the
test suite. Every other combination is generated on first use by :mod:`workbench.codegen`
from the symbolic model (a few to a few tens of seconds of sympy, once), written to the cache
(``<cache>/variants/<key>/model_<tag>.py``, atomically) and imported from there; numba caches
its compiled functions next to it. The key hashes the sources the generated text depends on
(the symbolic model, the code generator, the parameters, the options and this module), so a
change to any of them generates afresh, and every generated module carries the hash of its own
text (``MODEL_KEY``), which tags its compiled integrator and loops. The module is imported
under a name made from the hash of its text too: numba's cached machine code refers to the
module by name, so the same text must not appear under two names (it did when the name came
from the folder: a variant whose text survived a change of the sources then failed to load
its cached integrator, ``ModuleNotFoundError: workbench._variants``).

Examples
--------
>>> from workbench.options import ModelOptions
>>> module(ModelOptions()).__name__
'workbench._generated'
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import sys
import tempfile
import threading
from pathlib import Path

from .. import _generated
from .._io import atomic_write_text
from ..options import ModelOptions
from .friction import is_builtin

__all__ = ["module", "variant_dir", "file_stem", "SOURCE_FILES"]

#: The package files whose text the generated modules depend on (relative to the package):
#: the friction laws declare their modes and name their symbolic laws.
SOURCE_FILES = ("codegen.py", "params.py", "options.py", "symbolic", "model/variants.py",
                "model/friction")

_MEMO: dict = {}
_LOCK = threading.Lock()


def _sources_key() -> str:
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for rel in SOURCE_FILES:
        path = root / rel
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def variant_dir() -> Path:
    """The folder of the generated variants of this version of the sources."""
    from .. import _numba_cache
    base = _numba_cache.cache_dir()
    root = Path(base).parent / "variants" if base else Path(tempfile.gettempdir()) / \
        "workbench-variants"
    return root / _sources_key()


def _with_key(text: str) -> str:
    """`text` with ``MODEL_KEY`` set to the hash of the text itself."""
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    return text.replace("MODEL_TAG = ", f"MODEL_KEY = {key!r}\nMODEL_TAG = ", 1)


def _intact(text: str) -> bool:
    """True when `text` is a generated module whose ``MODEL_KEY`` is the hash of the rest of
    it (:func:`_with_key`): not truncated, not edited."""
    marker = "MODEL_KEY = "
    i = text.find(marker)
    if i < 0:
        return False
    j = text.find("\n", i)
    if j < 0:
        return False
    key = text[i + len(marker):j].strip().strip("'\"")
    rest = text[:i] + text[j + 1:]
    return hashlib.sha256(rest.encode()).hexdigest()[:16] == key


def file_stem(options) -> str:
    """The name of the generated module of `options` in :func:`variant_dir`: ``model_`` and
    its tag, and for a friction law from outside the package (whose sources do not key the
    folder) the hash of the file that defines it.

    Examples
    --------
    >>> file_stem(ModelOptions(spool=True, friction="lugre"))
    'model_spool_lugre'
    """
    stem = f"model_{options.tag.replace('-', '_')}"
    law = options.law
    if not is_builtin(law):
        src = Path(inspect.getfile(type(law))).read_bytes()
        stem += "_" + hashlib.sha256(src).hexdigest()[:12]
    return stem


def module(options=None):
    """The generated model module of `options` (the base model for None or all off)."""
    options = ModelOptions.coerce(options)
    if options.is_base:
        return _generated
    with _LOCK:
        mod = _MEMO.get(options)
        if mod is not None:
            return mod
        folder = variant_dir()
        path = folder / f"{file_stem(options)}.py"
        if path.is_file() and not _intact(path.read_text(encoding="utf-8", errors="replace")):
            import warnings
            from .._numba_cache import CacheWarning
            warnings.warn(f"workbench: the generated model {path} is not intact (truncated or "
                          "edited); it is generated afresh", CacheWarning, stacklevel=2)
            path.unlink()
        if not path.is_file():
            from ..codegen import generate_source
            from .._jit import announce
            announce(("variant", options.tag), f"generating the model {options.tag!r} from "
                     "the symbolic model (first use on this machine: 10-30 s of sympy, then "
                     "its compiled code; cached afterwards)")
            folder.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, _with_key(generate_source(options)))
        # named by the hash of its text: numba's disk cache of the integrator (tagged by the
        # text's MODEL_KEY) refers to the module by name, so one text has one name whichever
        # folder (version of the sources) it was written to
        text_key = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        name = f"workbench._variants.{path.stem}_{text_key}"
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        _MEMO[options] = mod
        return mod
