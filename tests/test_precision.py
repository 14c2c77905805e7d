"""The precision rules (workbench._precision, analysis._common's formatting rule) and what they
are for: a design, the runs it drives and the numbers the studies write are the same bytes on
every BLAS kernel. ``test_the_pieces_are_the_same_bytes_on_two_blas_kernels`` builds them in
subprocesses under ``OPENBLAS_CORETYPE=Haswell`` and ``=Prescott`` and compares.
"""
from __future__ import annotations

import ctypes
import glob
import hashlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench._precision import DESIGN_DIGITS, significant, to_std

ROOT = Path(__file__).resolve().parent.parent
KERNELS = ("Haswell", "Prescott")


# ------------------------------------------------------------------ the rules
def test_significant_keeps_the_digits_and_the_specials():
    assert significant(5962.462543549066) == 5962.4625
    assert significant(-94252.12519000171) == -94252.125
    assert significant([0.8793071185479675, 0.0, math.inf]) == [0.87930712, 0.0, math.inf]
    assert math.isnan(significant(math.nan))
    assert significant(np.array([[1.0 / 3.0]]), 3) == [0.333]
    # correctly rounded decimal: the nearest double to the 8-digit decimal, on every machine
    assert significant(2.0 / 3.0) == float("0.66666667")


@pytest.mark.parametrize("digits", [0, 18, 2.0, True])
def test_significant_refuses_a_bad_digit_count(digits):
    with pytest.raises(ValueError, match=r"digits must be an integer from 1 to 17"):
        significant(1.0, digits)


def test_to_std_rounds_two_places_below_the_std():
    assert to_std(0.58000023421254, 2.342e-06) == 0.58000023
    assert to_std(0.5533724541229366, 8.35e-4) == 0.553372
    assert to_std(24.016027216994754, 7.9e-3) == 24.01603
    # without a usable std: DESIGN_DIGITS significant digits
    for std in (0.0, math.nan, math.inf, -1.0):
        assert to_std(0.5533724541229366, std) == significant(0.5533724541229366)
    assert DESIGN_DIGITS == 8


def test_formatting_rule_kinds():
    from analysis._common import poles, rounded, upper_decade

    assert rounded({"a": [0.9999987405862681, 3], "b": None}) == {"a": [0.999998741, 3],
                                                                  "b": None}
    assert rounded(np.array([1.0 / 3.0 + 2j / 3.0]), 4).tolist() == [0.3333 + 0.6667j]
    # poles to 1e-9 of the largest: the 1e-15 noise of an integrator is 0, the slow pole
    # keeps its absolute digits
    z = poles([-1e-15, -0.030802613013259376, -723.66 + 3.0j])
    assert z.tolist() == pytest.approx([0.0, -0.0308026, -723.66 + 3.0j], abs=1e-12)
    assert z[0] == 0.0
    assert [upper_decade(x) for x in (1.7e-14, 4.57e-14, 1e-13, 0.0)] == [1e-13] * 3 + [0.0]


# ------------------------------------------------------------------ the two kernels
def _corename() -> str:
    """The kernel numpy's and scipy's OpenBLAS picked in this process."""
    import numpy
    import scipy

    names = []
    for pkg, libdir in ((numpy, "numpy.libs"), (scipy, "scipy.libs")):
        for path in sorted(glob.glob(str(Path(pkg.__file__).parent.parent / libdir
                                         / "*openblas*"))):
            lib = ctypes.CDLL(path)
            for fn in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                       "openblas_get_corename64_", "openblas_get_corename"):
                if hasattr(lib, fn):
                    getattr(lib, fn).restype = ctypes.c_char_p
                    names.append(getattr(lib, fn)().decode())
                    break
    return "/".join(names)


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


def pieces(out_dir: str) -> dict:
    """What a kernel could change, built in this process: the designed gains, runs of the
    chaotic paper-preset LQR and of the observer-fed force cascade, a least-squares fit, and
    the studies' written linear analysis (FigureSet's files). Name -> exact text or digest."""
    import control as ct

    import workbench as wb
    from analysis import frequency, model, validation
    from analysis._common import FigureSet
    from workbench import identification as ident
    from workbench import linear
    from workbench.controllers.observer import kalman_gain

    out = {"kernel": _corename()}
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    for name, p in (("consistent", pc), ("paper", pp)):
        out[f"lqr_{name}"] = repr(wb.design.lqr(p).gains)
        out[f"place_{name}"] = repr(wb.design.place([-60 + 110j, -60 - 110j, -50, -30],
                                                    p).gains)
    out["kalman"] = repr(kalman_gain(1e-3, 2.0, 5.3e-6))
    # the ESO's gains (a LAPACK solve) feed the ADRC's and the adaptive cascade's runs
    from workbench.controllers import registry
    for name in ("adrc", "cascade-adaptive"):
        c = registry.make(name, params=pc)
        out[f"pack_{name}"] = _digest(*c.pack(0.0, 1e-3))
    # the design study's chaotic run: the LQR designed on the consistent preset, paper plant
    lqr = wb.StateFeedback(*wb.design.lqr().gains, params=pp)
    res = wb.simulate(wb.Plant(pp), lqr, wb.reference.pulse(), 14.0)
    out["lqr_paper_run"] = _digest(res.y, res.u)
    cas = wb.ForceCascade.tuned()
    res = wb.simulate(wb.Plant(pc, model={"lines": True}), cas, wb.reference.pulse(), 14.0)
    out["cascade_lines_run"] = _digest(res.y, res.u)
    # a fit on a short synthetic record: values rounded below their std, and the replay
    data = ident.synthetic_rig_data(pc.replace(C=0.58, mass=0.55, Fdf=24.0), t_end=6.0,
                                    y0=-0.1, seed=7)
    fit = ident.fit_parameters(data, ("C", "mass", "Fdf"))
    out["fit_values"] = repr(fit.values)
    out["fit_replay"] = _digest(fit.sim.y)
    # the written linear analysis, by the studies' own writers: the frequency set's structure
    # and margins, the model set's modes (eigenvalues of every option), the validation set's
    # standard deviations and the controllers set's agreement residue
    fs = FigureSet("precision", "kernel check", root=Path(out_dir))
    frequency.write_structure(fs)
    frequency.write_margins(fs, frequency.margins_rows())
    fs.json("modes", {k: model._modes_json(linear.modes(linear.linearize(pc, 0.0, model=o)))
                      for k, o in model.VARIANTS.items()})
    fs.json("fit", dict(values=fit.values, std={n: validation._std(v)
                                                for n, v in fit.std.items()}))
    la = wb.design.loop_analysis(wb.design.lqr(pp))        # as design/margins.json
    fs.json("design", dict(K=wb.design.lqr().design["K"], gm_db=la.gm_db, pm_deg=la.pm,
                           w_gc=la.w_gc, w_pc=la.w_pc, max_pole=la.max_pole))
    for f in sorted(fs.dir.iterdir()):
        out[f"file:{f.name}"] = f.read_text()
    out["control"] = ct.__version__
    return out


def _run_pieces(kernel: str, tmp_path) -> dict:
    env = dict(os.environ, OPENBLAS_CORETYPE=kernel)
    code = ("import json, sys; from tests.test_precision import pieces; "
            "print(json.dumps(pieces(sys.argv[1])))")
    out_dir = tmp_path / kernel
    out_dir.mkdir()
    proc = subprocess.run([sys.executable, "-c", code, str(out_dir)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_the_pieces_are_the_same_bytes_on_two_blas_kernels(tmp_path):
    """Under two OpenBLAS kernels (their LAPACK results differ in the last digits: 1e-15 to
    1e-13 relative for the LQR gains, up to 1.4e-9 for a fit), the designs, the runs they
    drive, the fit and the studies' written numbers are identical, byte for byte."""
    if "avx2" not in Path("/proc/cpuinfo").read_text():
        pytest.skip("the Haswell kernel needs AVX2")
    a, b = (_run_pieces(k, tmp_path) for k in KERNELS)
    # the two processes really ran different kernels (OpenBLAS reports Prescott as Katmai)
    assert a.pop("kernel") != b.pop("kernel")
    differ = sorted(k for k in a if a[k] != b.get(k))
    assert not differ, {k: (a[k][:300], b.get(k, "")[:300]) for k in differ}
    assert len(a) >= 12
