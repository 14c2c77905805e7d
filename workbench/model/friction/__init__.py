"""The friction laws of the model option ``friction``: one module per law, behind one protocol.

Each law is a :class:`FrictionLaw` (:mod:`.base`: the protocol, its checker and the registry)
that declares its symbolic law, its mode codes, its hybrid guards, its parameter checks, its
substep advice, its linearisation, its continuous-time frictions and its after-run hooks; the
guards share their pieces (:mod:`.common`). The package's laws:

=================  =====================================================================
law                module
=================  =====================================================================
``zeroband``       :mod:`.zeroband`: Eq. 22, the paper's (the default)
``zeroband_stop``  :mod:`.zeroband_stop`: Eq. 22 with a stop force inside the band
``stribeck``       :mod:`.stribeck`: a Stribeck curve with a stick mode
``lugre``          :mod:`.lugre`: the LuGre law, its bristle deflection a state
=================  =====================================================================

Every caller (the model options, the symbolic model, the code generator, the compiled
numerics, the simulator, the linear models, the studies) asks :func:`get_law` or iterates over
:data:`LAWS`; a new law is one module here (or in a user's code) plus its symbolic law, and
:func:`register`.
"""
from __future__ import annotations

from . import lugre, stribeck, zeroband, zeroband_stop
from .base import (CONTINUOUS, GUARD_TEMPLATES, LAWS, FrictionLaw, check_law, get_law,
                   is_builtin, register, unregister)

__all__ = ["FrictionLaw", "check_law", "register", "unregister", "get_law", "LAWS",
           "CONTINUOUS", "GUARD_TEMPLATES", "is_builtin", "zeroband", "zeroband_stop",
           "stribeck", "lugre"]

for _law in (zeroband.LAW, zeroband_stop.LAW, stribeck.LAW, lugre.LAW):
    register(_law)
