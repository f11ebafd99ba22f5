"""Serial and `mpirun -n 2` runs of the same scene give the same force history (1e-6 relative), with the
cohesive crack too (damage starts at about 28 um of travel in the plane-strain case), with the axisymmetric core
eroding (the hole runs through the ranks' ghost cells; by the local criterion and by Griffith's, whose trial erosions
are kept or undone alike on both partitions), with the plane-strain strip consumed under friction (the contact by
augmented Lagrangian: its multiplier on the ranks' ghost nodes; Newton's full-or-secant line search, whose kept
trial residual is agreed on by every rank) and by the nonlocal criterion (its averaged loading
solved across the ranks), and for an impact into viscoelastic skin (the
needle's own dynamics and the quadrature-point internal variables), and with Coulomb friction on the needle."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from skinfem.scene import load_scene
from skinfem.simulation import run

REPO = Path(__file__).resolve().parent.parent
CASES = {
    "axisymmetric": ["motion.final_depth_mm=0.03"],
    "quarter": ['skin.model="quarter"', "motion.final_depth_mm=0.008", "mesh.size_path_mm=0.01",
                "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.03"],
    "crack": ['skin.model="plane-strain"', "cohesive.enabled=true", "motion.final_depth_mm=0.07",
              "mesh.size_path_mm=0.008"],
    "crack-friction": ['skin.model="plane-strain"', "cohesive.enabled=true", "motion.final_depth_mm=0.05",
                       "mesh.size_path_mm=0.008", "contact.friction_coefficient=0.3"],
    "erosion": ["cohesive.enabled=true", 'solver.analysis="hybrid"', 'solver.snap="dynamic-relaxation"',
                "mesh.size_path_mm=0.01", "solver.dt_max_s=0.02", "solver.dt_initial_s=0.01",
                "motion.final_depth_mm=0.078"],
    "erosion-griffith": ["cohesive.enabled=true", 'cohesive.core_criterion="griffith"',
                         'solver.snap="dynamic-relaxation"', "mesh.size_path_mm=0.01", "solver.dt_max_s=0.02",
                         "solver.dt_initial_s=0.01", "motion.final_depth_mm=0.05"],
    "erosion-located": ["cohesive.enabled=true", 'solver.analysis="dynamic"', "solver.rho_infinity=0",
                        'solver.locate_erosion="first"', "mesh.size_path_mm=0.01", "solver.dt_max_s=0.02",
                        "solver.dt_initial_s=0.01", "motion.final_depth_mm=0.0775"],
    "strip-friction": ['skin.model="plane-strain"', "cohesive.enabled=true", 'cohesive.mechanism="consumed-core"',
                       "cohesive.shear_toughness_J_per_m2=0.5", 'solver.analysis="hybrid"',
                       'solver.snap="dynamic-relaxation"', "mesh.size_path_mm=0.01", "solver.dt_max_s=0.02",
                       "solver.dt_initial_s=0.01", "motion.final_depth_mm=0.05", "contact.friction_coefficient=0.3",
                       'contact.enforcement="augmented-lagrangian"', 'solver.line_search="full-or-secant"'],
    "strip-nonlocal": ['skin.model="plane-strain"', "cohesive.enabled=true", 'cohesive.mechanism="consumed-core"',
                       'cohesive.core_criterion="nonlocal"', "cohesive.shear_toughness_J_per_m2=0.5",
                       'solver.analysis="hybrid"', 'solver.snap="dynamic-relaxation"', "mesh.size_path_mm=0.01",
                       "solver.dt_max_s=0.02", "solver.dt_initial_s=0.01", "motion.final_depth_mm=0.05"],
    "impact-viscoelastic": ['motion.drive="impact"', "motion.impact_velocity_mm_per_s=1000", "motion.final_time_s=4e-5",
                            "motion.final_depth_mm=0.03", "solver.dt_max_s=2e-6", "mesh.refine=0.5",
                            "skin.layers.1.prony=[{g = 0.3, tau_s = 1e-5}]"],
}
COMMON = ["output.render=false", "output.plots=false", "output.xdmf=true"]


@pytest.mark.parametrize("kind", sorted(CASES))
def test_serial_equals_two_ranks(kind, tmp_path):
    if shutil.which("mpirun") is None:
        pytest.fail("mpirun not found: the environment (env/packages.txt) installs openmpi-bin")
    overrides = CASES[kind] + COMMON
    serial = run(load_scene(None, overrides), tmp_path / "serial", log=lambda m: None).rows
    sets = sum((["--set", o] for o in overrides), [])
    p = subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "skinfem", "run", "--out",
                        str(tmp_path / "mpi"), *sets], capture_output=True, text=True, cwd=REPO, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    with open(tmp_path / "mpi" / "history.csv") as f:
        parallel = list(csv.DictReader(f))
    assert len(parallel) == len(serial) > 2
    for a, b in zip(serial, parallel):
        assert float(b["time_s"]) == pytest.approx(a["time_s"], rel=1e-9)
        for key in ("reaction_force_N", "support_reaction_N", "contact_area_mm2", "cohesive_dissipation_mJ",
                    "needle_velocity_mm_per_s", "kinetic_energy_mJ", "eroded_energy_mJ", "crack_through_mm",
                    "friction_force_N", "friction_dissipation_mJ"):
            assert float(b[key]) == pytest.approx(a[key], rel=1e-6, abs=1e-12), key
    assert (tmp_path / "mpi" / "fields.xdmf").exists()
    if kind == "crack":
        assert serial[-1]["cohesive_dissipation_mJ"] > 0  # the crack did start to open
    if kind == "crack-friction":  # the surface slid on the needle: friction worked and dissipated
        assert serial[-1]["friction_dissipation_mJ"] > 0 and serial[-1]["friction_force_N"] != 0.0
    if kind == "erosion":  # the axisymmetric core eroded, the hole cascading within a step across the ranks
        assert serial[-1]["eroded_energy_mJ"] > 0 and serial[-1]["crack_through_mm"] > 0.02
    if kind == "erosion-located":  # the step taken again shorter alike on both partitions, landing on the onset
        assert serial[-1]["eroded_energy_mJ"] > 0
        assert any(1.0 <= r["core_front_loading"] <= 1.03 and r["eroded_energy_mJ"] == 0.0 for r in serial)
    if kind == "strip-friction":  # the plane-strain strip consumed, the needle sliding on the hole's walls
        assert serial[-1]["eroded_energy_mJ"] > 0 and serial[-1]["friction_dissipation_mJ"] > 0
    if kind == "strip-nonlocal":  # the averaged loading solved across the ranks, the strip eroded alike
        assert serial[-1]["eroded_energy_mJ"] > 0
        for a, b in zip(serial, parallel):
            assert float(b["core_front_loading"]) == pytest.approx(a["core_front_loading"], rel=1e-6)
        assert 'Name="averaged_core_loading"' in (tmp_path / "mpi" / "fields.xdmf").read_text()  # for ParaView
    if kind == "erosion-griffith":  # trial erosions kept and undone alike on both partitions
        assert serial[-1]["eroded_energy_mJ"] > 0 and serial[-1]["crack_through_mm"] > 0.0


def _node_flags(folder: Path) -> dict:
    """{rounded reference position: (held, touchable), one per pattern} of every node in the ``nodes<rank>.npz``
    files of folder."""
    import numpy as np

    flags = {}
    for f in sorted(folder.glob("nodes*.npz")):
        d = np.load(f)
        for x, h, t in zip(np.round(d["X"], 9), d["held"], d["touchable"]):
            flags[tuple(x)] = (tuple(h), tuple(t))
    return flags


def test_a_node_is_skin_if_a_living_cell_on_any_rank_holds_it(tmp_path):
    """A node on the partition's edge whose owner does not hold every cell around it (one touching its cells only
    at that node lives on the other rank alone): held and touchable by the needle as in the serial run, node by
    node, with a scattered half of the mesh eroded in each of 24 patterns (the owner's view alone, as before
    2026-12-25, gets 3 nodes wrong here; the ranks' contact, friction and penetration then differed from the
    serial run's at such nodes)."""
    from rank_nodes import write_node_flags

    if shutil.which("mpirun") is None:
        pytest.fail("mpirun not found: the environment (env/packages.txt) installs openmpi-bin")
    (tmp_path / "serial").mkdir()
    (tmp_path / "mpi").mkdir()
    write_node_flags(tmp_path / "serial")
    p = subprocess.run(["mpirun", "-n", "2", sys.executable, str(REPO / "tests" / "rank_nodes.py"),
                        str(tmp_path / "mpi")], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    serial, parallel = _node_flags(tmp_path / "serial"), _node_flags(tmp_path / "mpi")
    assert serial.keys() == parallel.keys()
    held = [k for k, v in serial.items() if v[0][0]]
    assert 0 < len(held) < len(serial)  # a pattern erodes some of the nodes' cells, not all
    assert {k: v for k, v in parallel.items() if v != serial[k]} == {}


PICTURES = {
    "plane-strain": ['skin.model="plane-strain"', "motion.final_depth_mm=0.02", "mesh.size_path_mm=0.008"],
    "quarter": CASES["quarter"],
}


def _pixels(path: Path):
    import numpy as np
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


@pytest.mark.parametrize("kind", sorted(PICTURES))
def test_pictures_hold_every_rank(kind, tmp_path):
    """The cross-section of `mpirun -n 2` is drawn by rank 0 from both ranks' cells: the serial run's picture to
    the pixel, but for antialiasing (a rank's cells alone, or none, would leave half of it blank); in 3D the
    mirrored view is written too."""
    overrides = PICTURES[kind] + ["output.plots=false", "output.xdmf=false", "output.render=true"]
    run(load_scene(None, overrides), tmp_path / "serial", log=lambda m: None)
    sets = sum((["--set", o] for o in overrides), [])
    p = subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "skinfem", "run", "--out",
                        str(tmp_path / "mpi"), *sets], capture_output=True, text=True, cwd=REPO, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    a, b = _pixels(tmp_path / "serial" / "deformed.png"), _pixels(tmp_path / "mpi" / "deformed.png")
    assert a.shape == b.shape
    differ = (abs(a - b).max(axis=2) > 40).mean()
    assert differ < 0.002, f"{differ:.2%} of the pixels differ"
    if kind == "quarter":
        for folder in ("serial", "mpi"):
            assert (tmp_path / folder / "deformed_3d.png").stat().st_size > 20000
