"""Shared helpers: small scenes for physics checks (units mm, N, MPa, s)."""

from __future__ import annotations

import functools
import math
import shutil
import tempfile
from pathlib import Path

import pytest

from skinfem.scene import Scene, load_scene, scene_from_dict
from skinfem.simulation import RunResult, run


def half_space(shape: str = "rounded-cone", depth: float = 0.004, h: float = 0.001, tip: float = 0.02,
               model: str = "axisymmetric", mu: float = 4.0991, alpha: float = 2.9814, size: float = 2.0,
               kappa: float | None = None, **sections) -> Scene:
    """A large homogeneous block (one Ogden layer) indented to ``depth`` mm: a stand-in for a half-space."""
    data = dict(
        title=f"half-space {shape}",
        skin=dict(model=model, radius_mm=size,
                  layers=[dict(name="bulk", thickness_mm=size, mu_MPa=[mu], alpha=[alpha],
                               **({} if kappa is None else {"bulk_modulus_MPa": kappa}))]),
        cohesive=dict(radius_mm=0.05, depth_mm=0.1),
        needle=dict(shape=shape, tip_radius_mm=tip, base_radius_mm=0.1, length_mm=0.6),
        motion=dict(velocity_mm_per_s=1.0, ramp_time_s=0.0, final_depth_mm=depth),
        mesh=dict(size_path_mm=h, fine_radius_mm=max(0.03, 2.5 * tip), size_far_mm=0.25 * size, growth=0.25),
        solver=dict(dt_initial_s=depth / 6, dt_max_s=depth / 6),
        output=dict(xdmf=False, plots=False, render=False),
    )
    for k, v in sections.items():
        data.setdefault(k, {}).update(v)
    return scene_from_dict(data)


@functools.cache
def _run_once(path: Path, overrides: tuple[str, ...]) -> tuple[Scene, RunResult]:
    scene = load_scene(path, list(overrides))
    return scene, run(scene, None, log=lambda m: None)


def run_once(path: Path, overrides: list[str]) -> tuple[Scene, RunResult]:
    """The scene file at ``path`` with ``overrides``, run silently without output files; cached, so the tests that
    share a run (a fixture's parameters, a comparison of two runs) pay for it once per worker."""
    return _run_once(path, tuple(overrides))


PLANE_STRAIN_PUNCTURE = Path(__file__).resolve().parent.parent / "demos" / "puncture_plane_strain.toml"


def plane_strain_puncture(h: float, *overrides: str) -> tuple[Scene, RunResult]:
    """The plane-strain puncture demo under generalized-alpha dynamics throughout (the demo itself takes the hybrid
    analysis; ``overrides`` may choose another) to 200 um of travel with the mesh size ``h`` (mm) on the path,
    without output files: the run that the puncture and the hybrid analysis tests share (their modules are one xdist
    group, so one worker pays for it once)."""
    return run_once(PLANE_STRAIN_PUNCTURE, ["output.xdmf=false", "output.render=false", "output.plots=false",
                                            "motion.final_depth_mm=0.2", f"mesh.size_path_mm={h}",
                                            'solver.analysis="dynamic"', *overrides])


# The groups that take longest (CPU seconds on vm, 2026-12-20: 300, 226, 160, 150, 113, 81, 62), handed to the
# workers first so that no long group starts last and leaves one worker alone at the end (longest first).
LONGEST_FIRST = ("plane-strain-puncture", "test_erosion", "test_parallel", "test_puncture_quarter", "test_resume",
                 "test_cutting", "test_cohesive")


def _group(item) -> str:
    return item.get_closest_marker("xdist_group").args[0]  # every item has one (below)


@pytest.hookimpl(tryfirst=True)  # before xdist's own, which reads the groups
def pytest_collection_modifyitems(items):
    """One xdist group per test module (``--dist loadgroup`` then keeps a module's cached runs on one worker, as
    ``loadfile`` would), unless the module names a group it shares with others (``pytestmark``); the longest
    groups first."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))  # stable: each group's own order kept


def plane_strain_modulus(layer) -> float:
    """E* = E / (1 - nu^2) (MPa)."""
    return layer.youngs_modulus / (1.0 - layer.poisson_ratio**2)


def hertz_force(layer, R: float, d: float) -> float:
    """Hertz: rigid sphere of radius R (mm) at depth d (mm) on an elastic half-space: F = 4/3 E* sqrt(R) d^1.5 (N)."""
    return 4.0 / 3.0 * plane_strain_modulus(layer) * math.sqrt(R) * d**1.5


def sneddon_sphere_force(layer, R: float, d: float) -> float:
    """Sneddon's exact linear-elastic rigid sphere: d = a/2 ln((R+a)/(R-a)), F = E*/2 ((a^2+R^2) ln(..) - 2aR)."""
    lo, hi = 0.0, R * (1 - 1e-12)
    for _ in range(200):
        a = 0.5 * (lo + hi)
        lo, hi = (a, hi) if 0.5 * a * math.log((R + a) / (R - a)) < d else (lo, a)
    L = math.log((R + a) / (R - a))
    return 0.5 * plane_strain_modulus(layer) * ((a * a + R * R) * L - 2 * a * R)


def flat_punch_force(layer, a: float, d: float) -> float:
    """Boussinesq/Sneddon rigid flat punch of radius a: F = 2 E* a d (N)."""
    return 2.0 * plane_strain_modulus(layer) * a * d


@pytest.fixture(autouse=True)
def mpi_session_folder(monkeypatch, tmp_path_factory):
    """Each test's `mpirun` keeps Open MPI's session folder in a fresh folder of its own (TMPDIR), not in the shared
    /tmp. Open MPI names that folder by mpirun's process id (``prterun.<host>.<pid>.<uid>``) and refuses to start
    where it exists; a killed run leaves it behind (tests/test_resume.py kills runs on purpose), and with Linux's
    default of 32 768 process ids a later mpirun, in the same suite or the next one, may be given the same id. The
    folder's path is short: PMIx puts its sockets in it. This process's own temporary folders (pytest's, Python's)
    are fixed first, so that they stay where they were."""
    tmp_path_factory.getbasetemp()
    folder = tempfile.mkdtemp(prefix="mpi", dir=tempfile.gettempdir())
    monkeypatch.setenv("TMPDIR", folder)
    yield
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="session")
def tmp_out(tmp_path_factory):
    return tmp_path_factory.mktemp("runs")
