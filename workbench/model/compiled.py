"""The compiled numerics of a model: the friction guards and the integrator specialised to a
generated model module (:mod:`workbench._jit`).

``kernels(module)`` returns them for any generated model (the base model,
:mod:`workbench._generated`, or a variant of :mod:`workbench.model.variants`); :data:`BASE`
holds the base model's. Each is built once per process and cached on disk under its tag (the
model's name and, for a variant, the hash of its generated source).

The friction law of a model (its ``FRICTION``) is asked of the registry
(:func:`workbench.model.friction.get_law`) for the module of its hybrid guards (its
``guards``, whose ``TEMPLATES`` are specialised here to the model); nothing here names a law.
Adding a law (Dahl's, GMS, ...) is one module plus its symbolic law, registered with
:func:`workbench.model.friction.register` (the steps: :mod:`workbench.model.friction.base`),
and no edit here. A law from outside the package (registered by a test or a user) is compiled
per process under a tag of its own, never cached on disk (the cache folder is keyed by the
package's own sources).
"""
from __future__ import annotations

from types import SimpleNamespace

from .. import _generated
from .._jit import specialise
from . import hybrid
from .friction import get_law, is_builtin

__all__ = ["kernels", "BASE", "model_tag"]

_MEMO: dict = {}


def model_tag(model) -> str:
    """The tag of a generated model: ``base``, or the variant's name and source hash."""
    tag = getattr(model, "MODEL_TAG", "base")
    key = getattr(model, "MODEL_KEY", "")
    return tag if not key else f"{tag}_{key[:12]}"


def kernels(model, tag: str | None = None) -> SimpleNamespace:
    """The compiled friction guards and integrator of the generated model module `model`.

    Returns a namespace with ``model``, ``law`` (its
    :class:`~workbench.model.friction.FrictionLaw`), ``classify``, ``triggered``, ``gfun``,
    ``side_consts``, ``rk4``, ``advance``, ``march``, ``rhs_at``, ``rhs_smooth``, ``tag`` and
    ``cacheable`` (whether code built on it may be cached on disk: the law is package code).
    Each is compiled on its first call (nothing eagerly) and cached on disk on its own, so a
    loop built on them (one per controller) reuses them."""
    law = get_law(getattr(model, "FRICTION", "zeroband"))
    cacheable = is_builtin(law)
    tag = tag or model_tag(model)
    if not cacheable:                 # a law of its own: a tag of its own, per process
        tag = f"{tag}__law_{law.name}_{id(law)}"
    key = (model.__name__, tag)
    if key not in _MEMO:
        guards = law.guards
        fr = specialise(guards, guards.TEMPLATES, {"model": model}, tag, cache=cacheable)
        hy = specialise(hybrid, hybrid.TEMPLATES,
                        {"model": model, "classify": fr.classify, "triggered": fr.triggered,
                         "gfun": fr.gfun}, tag, cache=cacheable)
        _MEMO[key] = SimpleNamespace(model=model, tag=tag, law=law, cacheable=cacheable,
                                     **vars(fr), **vars(hy))
    return _MEMO[key]


#: The base model's compiled numerics (the paper's model, :mod:`workbench._generated`).
BASE = kernels(_generated, "base")
