"""The compiled numerics of a model: the friction guards and the integrator specialised to a
generated model module (:mod:`workbench._jit`).

``kernels(module)`` returns them for any generated model (the base model,
:mod:`workbench._generated`, or a variant of :mod:`workbench.model.variants`); :data:`BASE`
holds the base model's. Each is built once per process and cached on disk under its tag (the
model's name and, for a variant, the hash of its generated source).

The friction law of a model (its ``FRICTION``) picks the module of hybrid guards from
:data:`FRICTION_LAWS`: a new law is one template module there.
"""
from __future__ import annotations

from types import SimpleNamespace

from .. import _generated
from .._jit import specialise
from . import friction, friction_lugre, friction_stop, friction_stribeck, hybrid

__all__ = ["kernels", "BASE", "FRICTION_LAWS", "model_tag"]

#: Friction law name -> the module of its hybrid guards (classify, triggered, gfun templates).
FRICTION_LAWS = {"zeroband": friction, "zeroband_stop": friction_stop,
                 "stribeck": friction_stribeck, "lugre": friction_lugre}

_MEMO: dict = {}


def model_tag(model) -> str:
    """The tag of a generated model: ``base``, or the variant's name and source hash."""
    tag = getattr(model, "MODEL_TAG", "base")
    key = getattr(model, "MODEL_KEY", "")
    return tag if not key else f"{tag}_{key[:12]}"


def kernels(model, tag: str | None = None) -> SimpleNamespace:
    """The compiled friction guards and integrator of the generated model module `model`.

    Returns a namespace with ``model``, ``classify``, ``triggered``, ``gfun``, ``rk4``,
    ``advance``, ``rhs_at``, ``rhs_smooth`` and ``tag``."""
    tag = tag or model_tag(model)
    key = (model.__name__, tag)
    if key not in _MEMO:
        law = FRICTION_LAWS[getattr(model, "FRICTION", "zeroband")]
        fr = specialise(law, law.TEMPLATES, {"model": model}, tag)
        hy = specialise(hybrid, hybrid.TEMPLATES,
                        {"model": model, "classify": fr.classify, "triggered": fr.triggered,
                         "gfun": fr.gfun}, tag)
        _MEMO[key] = SimpleNamespace(model=model, tag=tag, **vars(fr), **vars(hy))
    return _MEMO[key]


#: The base model's compiled numerics (the paper's model, :mod:`workbench._generated`).
BASE = kernels(_generated, "base")
