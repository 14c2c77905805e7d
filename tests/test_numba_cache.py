"""The compiled-code cache survives its faults (workbench._numba_cache): a corrupt file is found
and the folder rebuilt with one warning, an unwritable location falls back to no disk cache
with one warning, WORKBENCH_CACHE_DIR chooses the place (or 'off'), and only the compiled
modules' sources key it. Each fault is made in a temporary folder."""
import os
import pickle
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numba
import pytest

from workbench import _numba_cache as nc

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def restore_cache_config():
    """configure() changes process-wide state: put it back after the test."""
    saved_dir, saved_state = numba.config.CACHE_DIR, dict(nc._state)
    yield
    numba.config.CACHE_DIR = saved_dir
    nc._state.clear()
    nc._state.update(saved_state)


def _fake_cache(folder: Path) -> Path:
    """A folder with numba-like cache files: an index (two pickles) and a data file."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "mod.fn-1.py311.nbi").write_bytes(pickle.dumps(1) + pickle.dumps({"a": 1}))
    data = folder / "mod.fn-1.py311.1.nbc"
    data.write_bytes(pickle.dumps(b"x" * 1000))
    return data


def test_corrupt_files_are_found(tmp_path):
    data = _fake_cache(tmp_path / "c")
    assert nc._corrupt_file(tmp_path / "c") is None
    data.write_bytes(data.read_bytes()[:50])             # truncated, as after a crash
    assert nc._corrupt_file(tmp_path / "c") == str(data)
    data.write_bytes(b"")                                 # empty
    assert nc._corrupt_file(tmp_path / "c") == str(data)


def test_a_corrupt_cache_is_rebuilt_with_one_warning(tmp_path, monkeypatch,
                                                      restore_cache_config):
    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path))
    folder = tmp_path / nc.sources_hash()
    data = _fake_cache(folder)
    data.write_bytes(data.read_bytes()[:10])
    with pytest.warns(nc.CacheWarning, match="corrupt") as record:
        where = nc.configure()
    assert len(record) == 1 and where == str(folder)
    assert folder.is_dir() and not data.exists()         # emptied, to be rebuilt on use
    assert numba.config.CACHE_DIR == str(folder) and nc.cache_enabled()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nc.configure()                                    # now clean: no warning


def test_an_unwritable_location_falls_back_to_no_disk_cache(tmp_path, monkeypatch,
                                                            restore_cache_config):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(blocker / "cache"))
    with pytest.warns(nc.CacheWarning, match="cannot write the compiled-code cache") as rec:
        assert nc.configure() is None
    assert len(rec) == 1 and not nc.cache_enabled() and nc.cache_dir() is None


def test_off_means_no_disk_cache(monkeypatch, restore_cache_config):
    monkeypatch.setenv("WORKBENCH_CACHE_DIR", "off")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert nc.configure() is None
    assert not nc.cache_enabled()


def test_only_compiled_modules_key_the_cache(tmp_path):
    pkg = tmp_path / "workbench"
    shutil.copytree(ROOT / "workbench", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    h0 = nc.sources_hash(pkg)
    metrics = pkg / "metrics.py"                          # pure Python: not compiled
    metrics.write_text(metrics.read_text().replace('"""', '"""Edited. ', 1))
    assert nc.sources_hash(pkg) == h0
    pid = pkg / "controllers" / "pid.py"                  # compiled (a jit kernel)
    pid.write_text(pid.read_text() + "\n# edited\n")
    assert nc.sources_hash(pkg) != h0


@pytest.mark.slow
def test_a_truncated_loop_cache_file_in_a_real_run(tmp_path):
    """Fill a fresh cache with a real run, truncate the compiled loop's cache file, run again:
    one warning, the right answer (rebuilt), no UnpicklingError."""
    env = dict(os.environ, WORKBENCH_CACHE_DIR=str(tmp_path))
    code = ("import warnings; warnings.simplefilter('default'); import workbench as wb; "
            "r = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), "
            "0.2); print(repr(float(r.y[-1])))")
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=600, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    loops = sorted(tmp_path.rglob("*run__base*.nbc"))
    assert loops, list(tmp_path.rglob("*"))[:20]
    loops[0].write_bytes(loops[0].read_bytes()[:100])
    second = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True, timeout=600, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert second.stdout == first.stdout
    assert second.stderr.count("CacheWarning") == 1 and "corrupt" in second.stderr


_RUN = ("import warnings; warnings.simplefilter('default'); import workbench as wb; "
        "r = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), "
        "0.2); print(repr(float(r.y[-1])))")


def _run(env, cwd):
    out = subprocess.run([sys.executable, "-c", _RUN], env=env, capture_output=True, text=True,
                         timeout=900, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out


@pytest.mark.slow
def test_a_replaced_or_swapped_data_file_is_compiled_afresh_with_a_warning(tmp_path):
    """Issue 19, item 10: a .nbc replaced by a valid pickle of junk, and two .nbc files
    swapped, pass the import-time scan (they parse); their checksum files catch them before
    numba unpickles them: a warning each, the right answer, and the files rewritten."""
    env = dict(os.environ, WORKBENCH_CACHE_DIR=str(tmp_path))
    env.pop("WORKBENCH_QUIET", None)
    first = _run(env, tmp_path)
    # issue 19, item 13: a first compile says so, once, with what and about how long
    assert first.stderr.count("workbench: compiling the simulator loop for IncrementalPID on "
                              "the base model (first use on this machine: about") == 1
    data = sorted(tmp_path.rglob("*.nbc"))
    assert len(data) > 3 and all(Path(str(f) + nc.SUM_SUFFIX).exists() for f in data)
    loop = next(f for f in data if "run__base" in f.name)
    loop.write_bytes(pickle.dumps({"junk": list(range(100))}))
    second = _run(env, tmp_path)
    assert second.stdout == first.stdout
    assert second.stderr.count("CacheWarning") == 1 and "replaced or swapped" in second.stderr
    assert "junk" not in loop.read_bytes().decode("latin-1")          # rewritten
    a = loop                                          # both loaded by every run
    b = next(f for f in data if "advance__base" in f.name)
    ba, bb = a.read_bytes(), b.read_bytes()
    a.write_bytes(bb)
    b.write_bytes(ba)
    third = _run(env, tmp_path)
    assert third.stdout == first.stdout and "workbench: compiling" not in third.stderr
    assert 1 <= third.stderr.count("CacheWarning") <= 2 and "replaced or swapped" in third.stderr


@pytest.mark.slow
def test_a_truncated_generated_model_variant_is_generated_afresh_with_a_warning():
    """Issue 19, item 10: the generated module of a model option, cut short after a crash,
    is found by its MODEL_KEY (the hash of its own text) and generated again."""
    from workbench.model import variants
    from workbench.options import ModelOptions
    opts = ModelOptions(centre="continuous")
    mod = variants.module(opts)
    path = Path(mod.__file__)
    text = path.read_text()
    assert variants._intact(text)
    path.write_text(text[: len(text) // 2])
    variants._MEMO.pop(opts, None)
    with pytest.warns(nc.CacheWarning, match="not intact"):
        again = variants.module(opts)
    assert variants._intact(path.read_text()) and again.MODEL_KEY == mod.MODEL_KEY
