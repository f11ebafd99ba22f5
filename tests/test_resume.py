"""kill -9 in the middle of a run loses at most the step in progress: the history and every finished field output
stay readable, and ``skinfem run --resume DIR`` continues from the last checkpoint to the same history as the
uninterrupted run (1e-8 relative, every column but the wall time; 1e-15 absolute for what is zero to roundoff),
serial and with 2 ranks (the resumed run's
partition is another: the partitioner is not deterministic), for a crack with friction, an impact into Prony
layers, and the eroding axisymmetric core under the hybrid analysis."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from skinfem.scene import load_run_scene
from skinfem.simulation import run

REPO = Path(__file__).resolve().parent.parent
CASES = {
    "crack-friction": ['skin.model="plane-strain"', "cohesive.enabled=true", "motion.final_depth_mm=0.05",
                       "mesh.size_path_mm=0.008", "contact.friction_coefficient=0.3",
                       'contact.enforcement="augmented-lagrangian"'],  # the contact multiplier resumed too
    "impact-prony": ['motion.drive="impact"', "motion.impact_velocity_mm_per_s=1000", "motion.final_time_s=4e-5",
                     "motion.final_depth_mm=0.03", "solver.dt_max_s=2e-6", "mesh.refine=0.5",
                     "skin.layers.1.prony=[{g = 0.3, tau_s = 1e-5}]"],
    "erosion-hybrid": ["cohesive.enabled=true", 'solver.analysis="hybrid"', 'solver.snap="dynamic-relaxation"',
                       "mesh.size_path_mm=0.01", "solver.dt_max_s=0.02", "solver.dt_initial_s=0.01",
                       "motion.final_depth_mm=0.078"],
}
COMMON = ["output.render=false", "output.plots=false"]


def _cmd(ranks: int, *args: str) -> list[str]:
    pre = ["mpirun", "-n", str(ranks)] if ranks > 1 else []
    return [*pre, sys.executable, "-m", "skinfem", "run", *args]


def _rows(folder: Path) -> list[dict]:
    with open(folder / "history.csv") as f:
        return list(csv.DictReader(f))


def _kill_after(cmd: list[str], history: Path, rows: int) -> int:
    """Start cmd, SIGKILL its process group once history holds ``rows`` rows; the rows it had."""
    p = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and p.poll() is None:
        if history.exists() and len(history.read_text().splitlines()) > rows:
            os.killpg(p.pid, signal.SIGKILL)
            break
        time.sleep(0.02)
    p.wait()
    _kill_strays(str(history.parent))
    assert p.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    return len(history.read_text().splitlines()) - 1


def _kill_strays(marker: str) -> None:
    """SIGKILL what is left of a killed run: Open MPI's ranks are not in mpirun's process group, and outlive it."""
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            args = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if marker.encode() in args and int(proc.name) != os.getpid():
            try:
                os.kill(int(proc.name), signal.SIGKILL)
            except OSError:
                pass


def _fields_readable(folder: Path) -> int:
    """The number of outputs fields.xdmf lists; every data file it points to opens and holds finite values."""
    tree = ET.parse(folder / "fields.xdmf")
    files = {item.text.split(":")[0] for item in tree.iter("DataItem")}
    for name in files:
        with h5py.File(folder / name, "r") as h5:
            data = []
            h5.visititems(lambda k, v: data.append(v[()]) if isinstance(v, h5py.Dataset) else None)
            assert data and all(np.all(np.isfinite(a)) for a in data)
    series = [g for g in tree.iter("Grid") if g.get("Name") == "displacement_mm" and g.get("GridType") == "Collection"]
    return sum(1 for g in series[0] if g.tag == "Grid")


@pytest.mark.parametrize("case,ranks", [("crack-friction", 1), ("crack-friction", 2), ("impact-prony", 1),
                                        ("impact-prony", 2), ("erosion-hybrid", 2)])
def test_killed_run_resumes_to_the_uninterrupted_history(case, ranks, tmp_path):
    if ranks > 1 and shutil.which("mpirun") is None:
        pytest.fail("mpirun not found: the environment (env/packages.txt) installs openmpi-bin")
    sets = sum((["--set", o] for o in CASES[case] + COMMON), [])
    full, killed = tmp_path / "full", tmp_path / "killed"
    p = subprocess.run(_cmd(ranks, *sets, "--out", str(full)), cwd=REPO, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    reference = _rows(full)
    kept = _kill_after(_cmd(ranks, *sets, "--out", str(killed)), killed / "history.csv", len(reference) // 2)
    # what the killed run wrote is readable: its history rows, and every field output it finished
    assert len(_rows(killed)) == kept
    assert kept - 1 <= _fields_readable(killed) <= kept
    p = subprocess.run(_cmd(ranks, "--resume", str(killed)), cwd=REPO, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "resuming" in p.stdout
    resumed = _rows(killed)
    assert len(resumed) == len(reference)
    wall = [float(r["wall_s"]) for r in resumed]  # the run's wall time goes on from the checkpoint's, not from 0
    assert wall == sorted(wall) and wall[-1] > 0.0
    assert _fields_readable(killed) == len(reference)
    scale = max(abs(float(r["external_work_mJ"])) for r in reference)
    for a, b in zip(reference, resumed):
        for key, va in a.items():
            if key == "wall_s":
                continue
            try:
                x, y = float(va), float(b[key])
            except ValueError:
                assert b[key] == va, key
                continue
            # the energy residual is a difference of the energies: relative to the largest work; a quantity that is
            # zero to roundoff (a crack-line node's distance from the axis, 1e-19 mm) differs with the partition
            ref = scale if key == "energy_residual_mJ" else abs(x)
            if math.isnan(x):  # a quantity the run does not have (the crack's lead without a crack plane)
                assert math.isnan(y), (key, x, y)
                continue
            assert abs(x - y) <= 1e-8 * ref + 1e-15, (key, x, y)


def test_resume_refuses_what_it_cannot_continue(tmp_path):
    out = tmp_path / "r"
    sets = ["--set", "motion.final_depth_mm=0.004", "--set", "output.render=false"]
    assert subprocess.run(_cmd(1, *sets, "--out", str(out)), cwd=REPO, capture_output=True).returncode == 0
    # another scene than the run's own
    (out / "scene.toml").write_text((out / "scene.toml").read_text().replace("size_path_mm = 0.004",
                                                                              "size_path_mm = 0.005"))
    p = subprocess.run(_cmd(1, "--resume", str(out)), cwd=REPO, capture_output=True, text=True)
    assert p.returncode == 2 and "another mesh" in p.stderr and "Traceback" not in p.stderr
    # the run's mesh, other physics: friction, whose state the checkpoint does not hold
    scene = (out / "scene.toml").read_text()
    (out / "scene.toml").write_text(scene.replace("size_path_mm = 0.005", "size_path_mm = 0.004")
                                    .replace("friction_coefficient = 0.0", "friction_coefficient = 0.3"))
    p = subprocess.run(_cmd(1, "--resume", str(out)), cwd=REPO, capture_output=True, text=True)
    assert p.returncode == 2 and "holds no 'problem/friction/" in p.stderr and "Traceback" not in p.stderr
    (out / "scene.toml").write_text(scene)
    p = subprocess.run(_cmd(1, "--resume", str(tmp_path)), cwd=REPO, capture_output=True, text=True)
    assert p.returncode == 2 and "no scene.toml" in p.stderr
    p = subprocess.run(_cmd(1, "--resume", str(out), "--set", "mesh.refine=2"), cwd=REPO, capture_output=True,
                       text=True)
    assert p.returncode == 2 and "give no SCENE" in p.stderr
    shutil.rmtree(out / "checkpoint")
    (out / "scene.toml").write_text((out / "scene.toml").read_text().replace("size_path_mm = 0.005",
                                                                              "size_path_mm = 0.004"))
    p = subprocess.run(_cmd(1, "--resume", str(out)), cwd=REPO, capture_output=True, text=True)
    assert p.returncode == 2 and "no checkpoint" in p.stderr


def test_a_checkpoint_from_before_a_column_resumes_with_nan_in_it(tmp_path):
    """A run checkpointed before ``failed_newton_iterations`` existed (the column removed from the checkpoint's
    rows and totals) resumes: the old rows hold NaN there (not measured, not a guessed 0), the new rows their
    counts, and the run's last line says its total of failed attempts is not whole."""
    out = tmp_path / "r"
    sets = sum((["--set", o] for o in ["motion.final_depth_mm=0.02", *COMMON]), [])
    _kill_after(_cmd(1, *sets, "--out", str(out)), out / "history.csv", 8)
    latest = json.loads((out / "checkpoint" / "latest.json").read_text())
    path = out / "checkpoint" / f"state.{latest['step']}.npz"
    with np.load(path) as z:
        state = dict(z)
    rows = json.loads(str(state["d:rows/v:"]))
    for row in rows:
        del row["failed_newton_iterations"]
    state["d:rows/v:"] = np.asarray(json.dumps(rows))
    del state["d:totals/d:failed_newton/v:"]
    np.savez(path, **state)
    said: list[str] = []
    resumed = run(load_run_scene(out / "scene.toml"), out, resume=True, log=said.append)
    column = resumed.history["failed_newton_iterations"]
    assert len(resumed.rows) > len(rows) and np.isnan(column[: len(rows)]).all()
    assert np.isfinite(column[len(rows):]).all() and np.isnan(resumed.failed_newton)
    assert "not counted before the checkpoint" in said[-1]


def test_a_resume_clears_what_a_killed_write_left_in_the_fields_folder(tmp_path):
    """A run killed while HDF5 opened an output file leaves beside it a lock-test file (``step_<n>.h5.locktest``,
    seen in CI with 2 ranks): the resume deletes it with the outputs it writes again, and leaves other files alone."""
    out = tmp_path / "r"
    sets = sum((["--set", o] for o in ["motion.final_depth_mm=0.02", *COMMON]), [])
    kept = _kill_after(_cmd(1, *sets, "--out", str(out)), out / "history.csv", 8)
    fields = out / "fields"
    stray, other = fields / f"step_{kept + 1:06d}.h5.locktest", fields / "notes.txt"
    stray.write_bytes(b"")
    other.write_text("the user's")
    resumed = run(load_run_scene(out / "scene.toml"), out, resume=True, log=lambda s: None)
    assert len(resumed.rows) > kept and not stray.exists() and other.read_text() == "the user's"
