"""Checkpoints: the whole state of a run between two steps, written so that a kill at any moment leaves the last
complete one readable, and read back by ``skinfem run --resume DIR``.

A state is a nested dict (lists allowed) of dolfinx Functions, numbers, strings and None
(:meth:`skinfem.stepping.Stepper.state`, :meth:`skinfem.problem.Problem.state`, ...); numbers are the same on
every rank. A Function is stored independently of the partition, by the original (input) index of each cell and
the cell-local dof, so that a run resumes on a mesh partitioned otherwise (on another number of ranks, or by a
threaded partitioner). Rank 0 gathers and writes ``checkpoint/state.<n>.npz`` (to a temporary name, synced, then
renamed) and then ``checkpoint/latest.json`` (step, time, mesh fingerprint) the same way, and removes older states.
Resuming reads the state into a template: the state of the freshly built run, whose Functions receive the values.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import dolfinx
import numpy as np
from mpi4py import MPI

_SEP = "/"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be resumed from (missing, or of another scene's mesh)."""


def _cells(f: dolfinx.fem.Function):
    """(owned cells, their original indices, their dofs) of the Function's mesh and space."""
    V = f.function_space
    msh = V.mesh
    n = msh.topology.index_map(msh.topology.dim).size_local
    orig = np.asarray(msh.topology.original_cell_index)
    return n, orig, V.dofmap.list, V.dofmap.index_map_bs


def _gather(f: dolfinx.fem.Function, comm: MPI.Comm) -> np.ndarray | None:
    """The Function's values per original cell, (cells, dofs per cell x block size), on rank 0 (None elsewhere)."""
    n, orig, dofs, bs = _cells(f)
    local = f.x.array.reshape(-1, bs)[dofs[:n]].reshape(n, -1)
    parts = comm.gather((orig[:n], local), root=0)
    if parts is None:  # not rank 0
        return None
    total = 1 + max((int(p[0].max()) for p in parts if p[0].size), default=-1)
    dense = np.zeros((total, local.shape[1]))
    for idx, vals in parts:
        dense[idx] = vals
    return dense


def _scatter(f: dolfinx.fem.Function, dense: np.ndarray) -> None:
    """Set the Function from its values per original cell (every local cell, ghosts included)."""
    n, orig, dofs, bs = _cells(f)
    if dense.shape[1] != dofs.shape[1] * bs:
        raise CheckpointError(f"checkpoint: {f.name} holds {dense.shape[1]} values per cell, the space "
                              f"{dofs.shape[1] * bs}")
    ncell = dofs.shape[0]
    a = f.x.array.reshape(-1, bs)
    a[dofs[:ncell].ravel()] = dense[orig[:ncell]].reshape(-1, bs)
    f.x.scatter_forward()


def flatten(state, comm: MPI.Comm, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested dicts and lists -> flat {path: array} (on rank 0: Functions gathered by original cell); the structure
    is kept in the keys (``d:`` dict entries, ``l:`` list items, ``n:`` None, ``f:`` a Function, ``v:`` a value)."""
    out: dict[str, np.ndarray] = {}
    if isinstance(state, dict):
        out[prefix + "e:dict"] = np.zeros(0)
        for k, v in state.items():
            out.update(flatten(v, comm, f"{prefix}d:{k}{_SEP}"))
    elif isinstance(state, (list, tuple)):
        out[prefix + "l:len"] = np.asarray(len(state))
        for i, v in enumerate(state):
            out.update(flatten(v, comm, f"{prefix}l:{i}{_SEP}"))
    elif state is None:
        out[prefix + "n:"] = np.zeros(0)
    elif isinstance(state, dolfinx.fem.Function):
        dense = _gather(state, comm)
        if dense is not None:
            out[prefix + "f:"] = dense
    else:
        out[prefix + "v:"] = np.asarray(state)
    return out


def _entry(flat: dict[str, np.ndarray], key: str) -> np.ndarray:
    """``flat[key]``, or a CheckpointError naming the run state the file does not hold (its scene had other
    physics)."""
    if key in flat:
        return flat[key]
    parts = [p.split(":", 1)[1] for p in key.split(_SEP) if ":" in p and not p.startswith(("v:", "f:", "n:"))]
    where = "/".join(q for q in parts if q) or "the run's state"
    raise CheckpointError(f"the checkpoint holds no {where!r}: it was written by a scene with other physics (resume "
                          "with the run's own scene.toml, unchanged)")


def fill(template, flat: dict[str, np.ndarray], prefix: str = ""):
    """The state of the file into the template's structure: its Functions set, its other leaves replaced."""
    if isinstance(template, dict):
        if not template:  # a dict of numbers whose keys the file gives
            head = prefix + "d:"
            keys = {k[len(head):].split(_SEP)[0] for k in flat if k.startswith(head)}
            return {k: fill(0.0, flat, f"{head}{k}{_SEP}") for k in sorted(keys)}
        return {k: fill(v, flat, f"{prefix}d:{k}{_SEP}") for k, v in template.items()}
    if isinstance(template, (list, tuple)):
        n = int(_entry(flat, prefix + "l:len"))
        if n != len(template):
            raise CheckpointError(f"checkpoint: {prefix} holds {n} entries, this run {len(template)}")
        return [fill(v, flat, f"{prefix}l:{i}{_SEP}") for i, v in enumerate(template)]
    if isinstance(template, dolfinx.fem.Function):
        _scatter(template, _entry(flat, prefix + "f:"))
        return template
    if prefix + "n:" in flat:
        return None
    v = _entry(flat, prefix + "v:")
    return v.item() if v.ndim == 0 else v


def fingerprint(msh) -> list[float]:
    """Global cell and vertex counts and the bounding box: the same mesh, or not (whatever the partition)."""
    comm = msh.comm
    tdim = msh.topology.dim
    n = msh.topology.index_map(tdim).size_global
    nv = msh.geometry.index_map().size_global
    x = msh.geometry.x
    lo = np.min(comm.allgather(x.min(axis=0) if x.size else np.full(3, np.inf)), axis=0)
    hi = np.max(comm.allgather(x.max(axis=0) if x.size else np.full(3, -np.inf)), axis=0)
    return [float(n), float(nv), *map(float, lo), *map(float, hi)]


def write(folder: Path, comm: MPI.Comm, step: int, time_s: float, state: dict, mesh_print: list[float]) -> None:
    """Write ``state`` as checkpoint ``step`` (collective); it counts once ``latest.json`` names it."""
    flat = flatten(state, comm)
    if comm.rank == 0:
        folder.mkdir(exist_ok=True)
        path = folder / f"state.{step}.npz"
        tmp = folder / f".state.{step}.tmp.npz"
        np.savez(tmp, **flat)  # type: ignore[arg-type]  # numpy's stub types the keyword arrays as bool
        _sync(tmp)
        os.replace(tmp, path)
        meta = dict(step=step, time_s=time_s, ranks=comm.size, mesh=mesh_print, state=path.name)
        tmp_meta = folder / ".latest.tmp.json"
        tmp_meta.write_text(json.dumps(meta))
        _sync(tmp_meta)
        os.replace(tmp_meta, folder / "latest.json")
        for old in folder.glob("state.*.npz"):
            if old != path:
                old.unlink(missing_ok=True)


def _sync(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def read(folder: Path, comm: MPI.Comm, mesh_print: list[float], template: dict) -> tuple[dict, dict]:
    """(state, meta) of the last complete checkpoint in ``folder``, read into ``template`` (collective)."""
    meta_path = folder / "latest.json"
    if not meta_path.is_file():
        raise CheckpointError(f"no checkpoint in {str(folder)!r} (the run wrote none: see output.checkpoint_steps)")
    meta = json.loads(meta_path.read_text())
    if not np.allclose(meta["mesh"], mesh_print, rtol=1e-12, atol=0.0):
        raise CheckpointError(f"the checkpoint in {str(folder)!r} is of another mesh than this scene builds "
                              "(resume with the run's own scene.toml)")
    with np.load(folder / meta["state"]) as data:
        flat = {k: data[k] for k in data.files}
    return fill(template, flat), meta
