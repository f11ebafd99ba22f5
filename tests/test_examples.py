"""Every worked example (demos/*.py) runs, in its cheap variant (SKINFEM_QUICK=1), and writes what it says."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p.name for p in (REPO / "demos").glob("*.py") if "# %% [markdown]" in p.read_text())


def test_the_examples_are_there():
    assert {"indentation.py", "puncture.py", "puncture_3d.py", "tip_radius.py", "impact_applicator.py",
            "deep_insertion.py"} <= set(EXAMPLES)


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_runs(name, tmp_path):
    env = {**os.environ, "SKINFEM_QUICK": "1", "SKINFEM_DEMO_OUT": str(tmp_path / "out")}
    p = subprocess.run([sys.executable, str(REPO / "demos" / name)], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    assert (tmp_path / "out").is_dir()
    if name != "tip_radius.py":
        assert (tmp_path / "out" / "history.csv").exists() and (tmp_path / "out" / "summary.md").exists()
    else:
        assert (tmp_path / "out" / "sweep.csv").exists()
