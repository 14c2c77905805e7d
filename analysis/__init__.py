"""Figure studies of the workbench. Each study module builds one figure set into figures/.

Run ``python -m analysis`` for all of them or ``python -m analysis NAME [NAME...]``.
"""
from __future__ import annotations

import importlib

__all__ = ["STUDIES", "load"]

#: Study name -> one-line description. Each is a module ``analysis.<name>`` with
#: ``build(fs: FigureSet) -> None``, ``TITLE`` and optionally ``QUICK`` settings.
STUDIES = {
    "simulation": "pulse response of the nonlinear loop under the Table 4 PID, both presets",
    "bench": "speed and agreement of wb.simulate against python-control and scipy",
    "frequency": "linearized plant and discrete PID loop: Bode, margins, root locus, validation",
    "estimation": "velocity estimation, zero band, friction identification, measured closed loop",
    "controllers": "PID against the RBF-tuned PID (Figs. 22-26): metrics, frozen-gain margins, robustness",
    "validation": "model against a synthetic rig record: bisection of C, least squares, Figs. 17-18",
    "design": "designed controllers against the paper's: pulse, sine, targets, margins",
    "ensembles": "Monte-Carlo of the rig's spread, the PID's Kp x Ki map, sensitivity (workbench.ensemble)",
    "model": "beyond the paper's model: each option on the pulse runs, poles, friction, rig metric",
    "robust": "every design on the rig a user has: the spread, the model options, small steps, the sine, the rig's sensors",
}


def load(name: str):
    """Import the study module `name`."""
    return importlib.import_module(f"analysis.{name}")
