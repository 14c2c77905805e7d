"""analysis/ensembles.py: the targets it counts are the design issue's, every controller runs the
same draws, and the quick build writes what it lists, in the house style, the same bytes twice."""
from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

import workbench as wb
from analysis import load
from analysis._common import FigureLayoutWarning, FigureSet
from workbench.design.benchmark import TARGETS as DESIGN_TARGETS

ens = load("ensembles")


def test_the_targets_are_the_design_issues():
    assert ens.TARGETS["band"] == DESIGN_TARGETS["fine_ideal"] == 5e-5      # 0.05 mm
    assert ens.TARGETS["within"] == DESIGN_TARGETS["within"]
    assert ens.TARGETS["rise"] == DESIGN_TARGETS["rise"]
    assert ens.TARGETS["overshoot"] == DESIGN_TARGETS["overshoot"]
    assert ens.TARGET_NAMES[0] == "within 0.05 mm from 1 s"


def test_meets_targets_counts_each_target_and_a_failed_run_meets_none():
    df = pd.DataFrame(dict(
        status=["ok", "ok", "ok", "ok", "failed"],
        settling_50um_max_s=[0.8, 1.2, 0.8, np.nan, 0.1],     # NaN: ends outside the band
        rise_time_max_s=[0.39, 0.39, 0.41, 0.39, 0.1],
        overshoot_max_m=[5e-4, 5e-4, 5e-4, 5e-4, 0.0],
        endstop_time_s=[0.0, 0.0, 0.0, 0.0, 0.0]))
    band, rise, over, stop, every = (s.tolist() for s in ens.meets_targets(df))
    assert band == [True, False, True, False, False]
    assert rise == [True, True, False, True, False]
    assert over == stop == [True, True, True, True, False]
    assert every == [True, False, False, False, False]


def test_bootstrap_and_halves():
    flags = np.array([True] * 30 + [False] * 70)
    share, lo, hi = ens.bootstrap(flags)
    assert share == 0.3 and lo < 0.3 < hi and hi - lo < 0.25
    assert ens.bootstrap(flags) == (share, lo, hi)                  # seeded
    assert ens.halves(flags) == (0.6, 0.0)


def test_every_controller_runs_the_same_draws():
    a = ens.mc_spec(wb.IncrementalPID.table4, 6, t_end=1.0)
    b = ens.mc_spec(ens.Nominal("sliding"), 3, t_end=1.0)
    assert [b.inputs(i) for i in range(3)] == [a.inputs(i) for i in range(3)]
    assert set(a.inputs(0)) >= set(ens.RANGES)
    assert ens.draws_for("pid") == ens.N_DRAWS == 1000
    assert ens.draws_for("sliding") == ens.N_DESIGN
    assert ens.draws_for("sliding", 8, 4) == 4 and ens.draws_for("pid", 8, 4) == 8


@pytest.mark.slow
def test_the_quick_build_lists_what_it_writes_warns_nothing_and_is_deterministic(tmp_path):
    """Two quick builds (a few draws of 14 s, a 3 x 3 map; ~10 s each): every listed figure is
    written with no FigureLayoutWarning (units in brackets, nothing cut off), and the second
    build changes no bytes."""
    outs = []
    for k in range(2):
        fs = FigureSet("ensembles", ens.TITLE, root=tmp_path / str(k), quick=True)
        with warnings.catch_warnings():
            warnings.simplefilter("error", FigureLayoutWarning)
            ens.build(fs)
        s = fs.finish()
        files = {p.name for p in fs.dir.iterdir()}
        assert {f["file"].split("/")[-1] for f in s["figures"]} == {
            "mc_distributions.png", "gain_map.png", "tornado.png"}
        assert {f"mc_{k}.csv" for k in ens.controllers()} <= files
        assert set(s["numbers"]["share_all_targets"]) == set(ens.controllers())
        outs.append({p.name: p.read_bytes() for p in fs.dir.iterdir()})
    assert outs[0] == outs[1]
    text = outs[0]["README.md"].decode()
    assert "the designed ones the first 4 of the same draws (a quick build" in text
    targets = pd.read_csv(tmp_path / "0" / "ensembles" / "targets.csv")
    assert set(targets["controller"]) == set(ens.controllers())
