"""Compilation helpers: the package's ``jit`` decorator and template specialisation.

``jit`` is ``numba.njit`` with the on-disk cache switched on exactly when the cache location
works (:mod:`workbench._numba_cache`); every compiled function of the package uses it.

Templates
---------
The hybrid integrator and the closed-loop runner are written once, as plain Python functions
marked with :func:`template`, against names that are bound later: ``model`` (a generated model
module: :mod:`workbench._generated` or a model variant), the friction law's guards, the
controller's step. :func:`specialise` makes compiled copies bound to concrete names: each copy
is the same code object with its own globals, compiled by numba with a qualified name that
carries a tag (``advance__base``, ``run__base__pid``), so that every specialisation has its own
entry in numba's on-disk cache. This is how the loop dispatches to a controller at compile time
(no if-chain over kernel ids, no function pointers: numba inlines the controller's step into
the loop) and how a model variant with more states reuses the integrator unchanged.

A specialisation is cached on disk only when everything it binds is package code (whose
sources key the cache folder); a user's controller step defined in a notebook is compiled per
process (``cache=False``).
"""
from __future__ import annotations

import os
import re
import sys
import types
from types import SimpleNamespace

import numba

from . import _numba_cache

__all__ = ["jit", "template", "specialise", "is_cached", "announce", "announced"]


def jit(fn=None, **options):
    """``numba.njit`` with ``cache=`` set by the cache configuration (usable bare or called).

    Examples
    --------
    >>> @jit(cache=False)          # a doctest has no file to cache for
    ... def twice(x):
    ...     return 2.0 * x
    >>> twice(1.5)
    3.0
    """
    options.setdefault("cache", _numba_cache.cache_enabled())

    def wrap(f):
        return numba.njit(**options)(f)
    return wrap if fn is None else wrap(fn)


def template(fn=None, **options):
    """Mark a plain Python function as a template for :func:`specialise` (it is returned
    unchanged, with its numba options attached; calling it uncompiled is not intended)."""
    def mark(f):
        f._jit_options = dict(options)
        return f
    return mark if fn is None else mark(fn)


_TAG = re.compile(r"[^0-9A-Za-z_]")


def specialise(module, names, bindings: dict, tag: str, cache: bool = True) -> SimpleNamespace:
    """Compiled copies of the template functions `names` of `module`, with `bindings` (name ->
    object) replacing the module's globals of those names.

    The copies see each other (a template calling another template of the same call gets the
    specialised one) and the rest of the module's globals as they are.

    Parameters
    ----------
    module : module
        Where the templates live.
    names : sequence of str
        Template function names (each marked with :func:`template`).
    bindings : dict
        Global names to bind: modules, compiled functions, constants.
    tag : str
        Identifies the specialisation in the qualified names (and so in the on-disk cache).
        Two specialisations with the same tag must bind the same things.
    cache : bool
        Cache on disk (only if the package cache works).

    Returns
    -------
    types.SimpleNamespace
        The compiled functions by name.
    """
    tag = _TAG.sub("_", tag)
    glob = dict(vars(module))
    glob.update(bindings)
    out = {}
    for name in names:
        f = getattr(module, name)
        opts = getattr(f, "_jit_options", None)
        if opts is None:
            raise TypeError(f"{module.__name__}.{name} is not a template")
        g = types.FunctionType(f.__code__, glob, name, f.__defaults__, f.__closure__)
        g.__qualname__ = f"{name}__{tag}"
        g.__module__ = module.__name__
        g.__doc__ = f.__doc__
        opts = dict(opts)
        opts["cache"] = bool(cache) and _numba_cache.cache_enabled()
        d = numba.njit(**opts)(g)
        glob[name] = d
        out[name] = d
    return SimpleNamespace(**out)


def is_cached(fn) -> bool:
    """True when the compiled function `fn` (a numba dispatcher) has an on-disk cache entry,
    so that its first call loads machine code instead of compiling."""
    cache_file = getattr(getattr(fn, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)
    return bool(index) and os.path.exists(index)


_ANNOUNCED: set = set()


def announce(key, text: str) -> None:
    """Print ``workbench: <text>`` on stderr once per process and `key`: a long compile or
    generation is about to start, so that a first run does not sit silent for half a minute
    (``WORKBENCH_QUIET=1`` silences it)."""
    if key in _ANNOUNCED or os.environ.get("WORKBENCH_QUIET"):
        return
    _ANNOUNCED.add(key)
    print(f"workbench: {text}", file=sys.stderr, flush=True)


def announced(key) -> bool:
    """True once :func:`announce` has been called with `key` in this process."""
    return key in _ANNOUNCED
