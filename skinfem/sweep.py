"""Sweeps: one scene run over the product of a grid of field values, in parallel processes.

``skinfem sweep SCENE --grid 'needle.tip_radius_mm=[0.005, 0.01, 0.02]' --grid 'motion.velocity_mm_per_s=[0.36, 1]'
--out DIR [--jobs N]``: every point's scene is validated before any runs; each point runs as its own
``skinfem run`` process in ``DIR/<field=value,...>``; a point whose run finished (its ``summary.md`` is written) is
skipped on a rerun, one that was stopped or killed resumes from its checkpoint. ``sweep.csv`` and ``sweep.md``
gather one row per point (its values, its status, breakthrough and largest force, cut depth, wall time) and
``sweep.png`` plots the largest force against the first grid field.
"""

from __future__ import annotations

import csv
import itertools
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

from .scene import SceneError, _parse_value, load_scene


def parse_grid(items: list[str]) -> list[tuple[str, list]]:
    """``field=[v1, v2, ...]`` items -> [(field, values)] (TOML lists)."""
    grid: list[tuple[str, list]] = []
    for item in items:
        if "=" not in item:
            raise SceneError(f"invalid --grid {item!r}: expected section.key=[value, ...]")
        key, text = (s.strip() for s in item.split("=", 1))
        values = _parse_value(text)
        if not isinstance(values, list) or not values:
            raise SceneError(f"invalid --grid {item!r}: the values must be a non-empty TOML list, e.g. [0.01, 0.02]")
        if key in (k for k, _ in grid):
            raise SceneError(f"invalid --grid {item!r}: {key} is swept twice")
        grid.append((key, values))
    return grid


def _value_text(v) -> str:
    import json

    return json.dumps(v) if isinstance(v, str) else repr(v).lower() if isinstance(v, bool) else repr(v)


def points(grid: list[tuple[str, list]]) -> list[dict]:
    """The product of the grid: one {field: value} per point."""
    keys = [k for k, _ in grid]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in grid))]


def label(point: dict) -> str:
    """The folder name of a point: its fields (last key) and values."""
    return ",".join(f"{k.split('.')[-1]}={str(v).replace('/', '_')}" for k, v in point.items())


def _finished(folder: Path) -> bool:
    return (folder / "summary.md").is_file()


@contextmanager
def mpirun_environment(ranks: int) -> Iterator[dict | None]:
    """The environment of a child run on ``ranks`` ranks (None, the parent's, for a serial one). Open MPI names its
    session folder by mpirun's process id and will not start where a killed run left one under that id, so each
    mpirun gets a fresh TMPDIR, removed after."""
    if ranks <= 1:
        yield None
        return
    folder = tempfile.mkdtemp(prefix="skinfem-mpi")
    try:
        yield {**os.environ, "TMPDIR": folder}
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def run(scene_path, overrides: list[str], grid_items: list[str], out: Path, jobs: int = 1, ranks: int = 1,
        log=print) -> list[dict]:
    """Run the sweep (see the module docstring); the table of its points."""
    grid = parse_grid(grid_items)
    todo = points(grid)
    sets = {label(p): list(overrides) + [f"{k}={_value_text(v)}" for k, v in p.items()] for p in todo}
    for name, s in sets.items():  # every point validated before any runs
        try:
            load_scene(scene_path, s)
        except SceneError as err:
            raise SceneError(f"sweep point {name}: {err}") from None
    out.mkdir(parents=True, exist_ok=True)

    def one(point: dict) -> dict:
        name = label(point)
        folder = out / name
        row = {**point, "point": name}
        if _finished(folder):
            return {**row, "status": "finished before (skipped)", **_results(folder)}
        pre = ["mpirun", "-n", str(ranks)] if ranks > 1 else []
        if (folder / "checkpoint" / "latest.json").is_file():
            cmd = [*pre, sys.executable, "-m", "skinfem", "run", "--resume", str(folder), "--quiet"]
        else:
            args = [str(scene_path)] if scene_path else []
            cmd = [*pre, sys.executable, "-m", "skinfem", "run", *args, *sum((["--set", s] for s in sets[name]), []),
                   "--out", str(folder), "--overwrite", "--quiet"]
        t0 = time.perf_counter()
        with mpirun_environment(ranks) as env:
            p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        status = "completed" if p.returncode == 0 else (p.stderr.strip().splitlines() or ["failed"])[-1][:200]
        log(f"skinfem sweep: {name}: {status} ({time.perf_counter() - t0:.0f} s)")
        return {**row, "status": status, **(_results(folder) if (folder / "history.csv").is_file() else {})}

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        table = list(pool.map(one, todo))
    _write(table, out, [k for k, _ in grid])
    return table


def _results(folder: Path) -> dict:
    """A finished (or stopped) point's numbers, from its history and events."""
    with open(folder / "history.csv") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    forces = [float(r["reaction_force_N"]) for r in rows]
    out = dict(largest_force_N=max(forces), travel_mm=float(rows[-1]["needle_travel_mm"]),
               cut_depth_mm=float(rows[-1]["crack_through_mm"]), wall_s=float(rows[-1]["wall_s"]))
    if (folder / "events.csv").is_file():
        with open(folder / "events.csv") as f:
            for e in csv.DictReader(f):
                if e["event"] == "insertion_force":
                    out.update(breakthrough_force_N=float(e["reaction_force_N"]),
                               breakthrough_travel_mm=float(e["needle_travel_mm"]))
                    out.setdefault("balanced_breakthrough_force_N", out["breakthrough_force_N"])
                if e["event"] == "balanced_insertion_force":  # the breakthrough's row was inside a snap
                    out["balanced_breakthrough_force_N"] = float(e["reaction_force_N"])
    return out


def _write(table: list[dict], out: Path, keys: list[str]) -> None:
    from .report import figure, markdown_table

    columns = list(dict.fromkeys(k for row in table for k in row))
    with open(out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(table)
    (out / "sweep.md").write_text(markdown_table(table) + "\n")
    x, rest = keys[0], keys[1:]
    with figure(out / "sweep.png", f"sweep over {', '.join(keys)}") as ax:
        groups: dict = {}
        for row in table:
            if "largest_force_N" in row and isinstance(row[x], (int, float)):
                groups.setdefault(tuple(row[k] for k in rest), []).append((row[x], row["largest_force_N"]))
        for g, pts in groups.items():
            pts.sort()
            ax.plot([p[0] for p in pts], [1e3 * p[1] for p in pts], "o-",
                    label=", ".join(f"{k.split('.')[-1]} = {v}" for k, v in zip(rest, g)) or None)
        ax.set_xlabel(x)
        ax.set_ylabel("largest needle force (mN)")
