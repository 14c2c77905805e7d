"""The tuned presets the controllers read: ``workbench/data/tuned.json``.

``PositionalPID.tuned()``, ``ForceCascade.tuned()``, ``ForceCascade.adaptive()``,
``SlidingMode.adaptive()`` and ``ADRC.design()`` read their parameters here, without importing
:mod:`workbench.design` (which builds on the controllers). The file is written by
``python -m workbench.design.presets`` (:mod:`workbench.design.presets`, which holds the
tuning settings and exposes the same dict as :data:`workbench.design.presets.TUNED`); nothing
in it is typed by hand.

Examples
--------
>>> sorted(TUNED)
['cascade_adaptive', 'force_cascade', 'positional_pid']
>>> sorted(tuned_params("positional_pid"))
['b', 'kd', 'ki', 'kp', 'tf']
>>> tuned_params("adrc", required=False)        # not tuned yet: no entry
{}
"""
from __future__ import annotations

import json
from pathlib import Path

__all__ = ["TUNED", "TUNED_PATH", "load_tuned", "tuned_params"]

#: Where the tuned values live.
TUNED_PATH = Path(__file__).resolve().parent.parent / "data" / "tuned.json"


def load_tuned(path: Path = TUNED_PATH) -> dict:
    """The tuned presets by structure name (an empty dict without the file)."""
    path = Path(path)
    if not path.exists():
        return {}
    return json.loads(path.read_text())


#: The tuned values by structure name: ``params`` (keyword arguments of the controller),
#: ``command`` and ``report`` (:meth:`workbench.design.TuneResult.report`).
TUNED = load_tuned()


def tuned_params(name: str, required: bool = True) -> dict:
    """A copy of the keyword parameters tuned for structure `name`; with ``required=False``
    an empty dict when there is no entry.

    Raises
    ------
    KeyError
        If `name` has no entry and `required` is true (with the command that makes it).
    """
    entry = TUNED.get(name)
    if entry is None:
        if not required:
            return {}
        raise KeyError(f"no tuned preset {name!r} in {TUNED_PATH} (make it with "
                       f"`python -m workbench.design.presets {name}`); have {sorted(TUNED)}")
    return dict(entry.get("params", {}))
