"""The suite tries at least 500 distinct bad inputs (the ``bad_input`` convention of
``tests/conftest.py``, counted by ``tests/count_bad_inputs.py``; the floor was raised from 150
with issue 19's cases: sweep files that name code, damaged results files, failing engines and
objectives, rig records that mislead, controllers stepped by hand with nan)."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_at_least_500_bad_inputs_are_tried():
    proc = subprocess.run([sys.executable, str(TESTS / "count_bad_inputs.py")],
                          capture_output=True, text=True, timeout=600, cwd=TESTS.parent)
    assert proc.returncode == 0, proc.stderr
    n = int(re.search(r"^bad_input cases: (\d+)$", proc.stdout, re.M).group(1))
    assert n >= 500, proc.stdout
    per_file = re.findall(r"^(test_\w+\.py) +bad_input +(\d+)", proc.stdout, re.M)
    assert sum(int(k) for _, k in per_file) == n
