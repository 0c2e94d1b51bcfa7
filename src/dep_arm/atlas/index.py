"""The atlas as an index: for each (start cell, target cell, ε), a short ranked list of C0 that reach it.

Built once from the Parquet parts of a coverage sweep (``dep-arm atlas`` or ``dep-arm sweep`` of
kind coverage with ``every_cell`` starts) and kept beside them in ``DIR/index/``: ``meta.json``
(what the atlas was made for, :mod:`.identity`, and its cells) and two arrays of shape
(start cells, ε, target cells, L), ``candidates.npy`` (1-based grid positions, 0: none) and
``steps.npy`` (the DEP step each reaches the cell's centre at), memory-mapped on load. A list
holds the cell's ``keep`` fewest-step candidates (the sweep's ``keep`` option), then its first
candidate in grid order when that is not among them, so L = keep + 1 (2 without ``keep``).

:meth:`AtlasIndex.query` ranks the candidates of the cells nearest a (start, target) pair.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dep_arm.atlas.identity import AtlasMismatchError, identity
from dep_arm.errors import ParameterError

INDEX = "index"
#: The index folder's format: another is rebuilt from the parts.
FORMAT = 1
#: Start cells and target cells a query draws on, at least (more when more candidates are asked for).
NEAREST_STARTS, NEAREST_TARGETS = 4, 9
_COLUMNS = ["arm", "kappa", "tau", "rho", "h", "c_reset", "steps", "grid", "resolution", "tolerance", "start_u",
            "start_v", "cell_u", "cell_v", "first_candidate", "first_step", "fastest_candidate", "fastest_step"]


@dataclass(frozen=True)
class Candidate:
    """One C0 an atlas proposes for a (start, target) pair.

    Attributes:
        index: 0-based position in the atlas' grid; C0: the candidate (n, n).
        start_cell, target_cell: the cells (u, v) whose list it came from.
        step: the DEP step at which it reaches that target cell's centre from that start cell's.
        distance: |start − start cell centre| + |target − target cell centre| [m].
    """

    index: int
    C0: np.ndarray
    start_cell: tuple[int, int]
    target_cell: tuple[int, int]
    step: int
    distance: float


class AtlasIndex:
    """The arrays of one atlas and what it was made for (:meth:`load`, :meth:`build`)."""

    def __init__(self, meta: dict, candidates: np.ndarray, steps: np.ndarray, folder: Path | None = None):
        self.meta, self.candidates, self.steps, self.folder = meta, candidates, steps, folder
        self.resolution = float(meta["resolution"])
        self.origin, self.e_u, self.e_v = (np.array(meta[k], dtype=float) for k in ("origin", "e_u", "e_v"))
        self.start_cells = np.array(meta["start_cells"], dtype=np.int64).reshape(-1, 2)
        self.target_cells = np.array(meta["target_cells"], dtype=np.int64).reshape(-1, 2)
        self.tolerances = [float(t) for t in meta["identity"]["tolerances"]]

    @property
    def identity(self) -> dict:
        return self.meta["identity"]

    @property
    def nbytes(self) -> int:
        return int(self.candidates.nbytes + self.steps.nbytes)

    def grid(self):
        """The atlas' C0 grid, as the sweep made it."""
        from dep_arm.search.samplers import make_sampler

        g = self.identity["grid"]
        if g["sampler"] != "grid":
            return make_sampler(g["sampler"], self.meta["n_joints"], candidates=g["candidates"], seed=g["seed"],
                                low=g["low"], high=g["high"])
        return make_sampler("grid", self.meta["n_joints"], grid_size=g["values_per_entry"], low=g["low"],
                            high=g["high"])

    def cell_of(self, point) -> np.ndarray:
        """The plane coordinates (u, v) of a point, in cells (floats), (2,)."""
        p = np.zeros(3)
        given = np.asarray(point, dtype=float).ravel()[:3]
        p[:len(given)] = given  # X,Y: on the plane z = 0, as dep_arm.tasks.as_point
        d = p - self.origin
        return np.array([d @ self.e_u, d @ self.e_v]) / self.resolution

    def query(self, start, target, tolerance: float, k: int = 16) -> list[Candidate]:
        """Up to ``k`` distinct C0 for reaching ``target`` from ``start`` [m] within ``tolerance``
        (one of the atlas' ε): the lists of the nearest start cells × the nearest target cells, in
        the order of the summed distance of the two cell centres to the two points, each list in
        its own order (fewest steps first). Candidates are proposals: verify before use."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ParameterError("k", k, "must be a whole number of candidates ≥ 1")
        matches = [i for i, t in enumerate(self.tolerances) if t == float(tolerance)]
        if not matches:
            raise AtlasMismatchError(f"the atlas has ε = {', '.join(f'{t:g}' for t in self.tolerances)} m, "
                                     f"not {tolerance:g} m")
        e = matches[0]
        L = self.candidates.shape[3]
        n_s = min(len(self.start_cells), NEAREST_STARTS + k // (4 * L))
        n_t = min(len(self.target_cells), NEAREST_TARGETS + k // L)
        ds = _nearest(self.start_cells, self.cell_of(start), n_s)
        dt = _nearest(self.target_cells, self.cell_of(target), n_t)
        rows_s, rows_t = ds[0], dt[0]
        cand = np.asarray(self.candidates[rows_s[:, None], e, rows_t[None, :]])  # (n_s, n_t, L)
        step = np.asarray(self.steps[rows_s[:, None], e, rows_t[None, :]])
        dist = (ds[1][:, None] + dt[1][None, :]) * self.resolution
        combo = np.argsort(dist.ravel(), kind="stable")
        si, ti = np.unravel_index(combo, dist.shape)
        flat_c = cand[si, ti].ravel()  # combos in order, each list in its order
        keep = flat_c > 0
        order = np.flatnonzero(keep)
        _, first = np.unique(flat_c[order], return_index=True)
        picked = order[np.sort(first)][:k]
        grid = self.grid()
        out = []
        for p in picked:
            c, slot = divmod(int(p), L)
            s_row, t_row = rows_s[si[c]], rows_t[ti[c]]
            index = int(flat_c[p]) - 1
            out.append(Candidate(index, grid.candidate(index), tuple(int(v) for v in self.start_cells[s_row]),
                                 tuple(int(v) for v in self.target_cells[t_row]), int(step[si[c], ti[c], slot]),
                                 float(dist[si[c], ti[c]])))
        return out

    # --- files --------------------------------------------------------------------------------

    def save(self, folder: Path) -> Path:
        """meta.json and the two arrays into ``folder`` (each file whole or not at all)."""
        from dep_arm._files import atomic_write
        from dep_arm.strict_json import strict_json

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for name, array in (("candidates.npy", self.candidates), ("steps.npy", self.steps)):
            atomic_write(folder / name, lambda tmp, a=array: _save_npy(tmp, a))
        # meta last: an index folder without it is incomplete and rebuilt.
        atomic_write(folder / "meta.json", lambda tmp: tmp.write_text(strict_json(self.meta, indent=1) + "\n"))
        return folder

    @classmethod
    def load(cls, folder: Path) -> AtlasIndex:
        folder = Path(folder)
        meta = json.loads((folder / "meta.json").read_text())
        if meta.get("format") != FORMAT:
            raise ValueError(f"index format {meta.get('format')!r}")
        return cls(meta, np.load(folder / "candidates.npy", mmap_mode="r"),
                   np.load(folder / "steps.npy", mmap_mode="r"), folder)

    @classmethod
    def build(cls, parts: Path) -> AtlasIndex:
        """The index of the coverage parts under ``parts`` (ParameterError when they are not one
        atlas: another kind, several arms or parameters, no cell starts)."""
        return _build(Path(parts))


def _save_npy(path: Path, array: np.ndarray) -> None:
    with open(path, "wb") as f:
        np.save(f, np.ascontiguousarray(array))


def _nearest(cells: np.ndarray, point: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the ``count`` cells nearest ``point`` (cells, floats) and their distances [cells]."""
    d = np.hypot(cells[:, 0] - point[0], cells[:, 1] - point[1])
    rows = np.argsort(d, kind="stable")[:count]
    return rows, d[rows]


def parts_digest(parts: Path) -> str:
    """A digest of the part files' names and sizes: it changes when a resumed sweep adds parts."""
    names = sorted(p for p in Path(parts).glob("*.parquet") if not p.name.startswith("."))
    digest = hashlib.sha256()
    for p in names:
        digest.update(f"{p.name}:{p.stat().st_size};".encode())
    return f"{len(names)}:{digest.hexdigest()[:16]}"


def _one(table, name: str, where: Path):
    values = table.column(name).unique().to_pylist()
    if len(values) != 1:
        raise ParameterError(name, values, f"takes {len(values)} values in the sweep {str(where)!r}; an atlas index "
                             "needs one (index each value's sweep on its own)")
    return values[0]


def _build(parts: Path) -> AtlasIndex:
    import pyarrow.compute as pc
    import pyarrow.dataset as ds

    from dep_arm.coverage.map import _plane_axes
    from dep_arm.params import DepParams

    if not parts.is_dir() or not any(parts.glob("*.parquet")):
        raise ParameterError("atlas", str(parts.parent), "holds no coverage parts (parts/*.parquet); build one "
                             "with dep-arm atlas --out DIR")
    dataset = ds.dataset(parts, format="parquet")
    names = dataset.schema.names
    if "cell_u" not in names or "start_u" not in names:
        raise ParameterError("atlas", str(parts.parent), "is not a coverage sweep (its parts have no cells)")
    kept = "kept_candidates" in names
    table = dataset.to_table(columns=_COLUMNS + (["kept_candidates", "kept_steps"] if kept else []))
    if table.column("start_u").null_count:
        raise ParameterError("atlas", str(parts.parent), "has starts that are not cells (list or random starts); "
                             "an atlas index needs every_cell starts")
    arm_name = _one(table, "arm", parts)
    params = DepParams(**{k: _one(table, k, parts) for k in ("kappa", "tau", "rho", "h", "c_reset")})
    steps, grid_text, resolution = (_one(table, k, parts) for k in ("steps", "grid", "resolution"))
    tolerances = sorted(table.column("tolerance").unique().to_pylist())
    arm = _load_arm(arm_name)
    grid_description = json.loads(grid_text)
    col = {n: table.column(n).to_numpy(zero_copy_only=False) for n in _COLUMNS[10:]}
    for n in ("first_candidate", "first_step", "fastest_candidate", "fastest_step"):
        col[n] = np.nan_to_num(table.column(n).to_numpy(zero_copy_only=False).astype(float), nan=0).astype(np.int64)
    starts = np.unique(np.stack([col["start_u"], col["start_v"]], 1), axis=0)
    targets = np.unique(np.stack([col["cell_u"], col["cell_v"]], 1), axis=0)
    s_row = _rows(starts, col["start_u"], col["start_v"])
    t_row = _rows(targets, col["cell_u"], col["cell_v"])
    e_row = np.searchsorted(tolerances, table.column("tolerance").to_numpy())
    if kept:
        lengths = pc.list_value_length(table.column("kept_candidates")).to_numpy(zero_copy_only=False)
        keep = int(lengths.max(initial=0))
    else:
        lengths, keep = None, 1  # the fastest stands in for the kept list
    L = keep + 1
    count = int(grid_description.get("candidates", 0)) or _grid_count(grid_description, arm.n_joints)
    cand_type = np.uint16 if count < 2**16 else np.uint32
    step_type = np.uint16 if steps < 2**16 else np.uint32
    cand = np.zeros((len(starts), len(tolerances), len(targets), L), dtype=cand_type)
    step = np.zeros_like(cand, dtype=step_type)
    if kept:
        flat_c = pc.list_flatten(table.column("kept_candidates")).to_numpy(zero_copy_only=False)
        flat_s = pc.list_flatten(table.column("kept_steps")).to_numpy(zero_copy_only=False)
        row = np.repeat(np.arange(len(lengths)), lengths)
        slot = np.arange(len(row)) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        cand[s_row[row], e_row[row], t_row[row], slot] = flat_c
        step[s_row[row], e_row[row], t_row[row], slot] = flat_s
        in_kept = np.zeros(len(lengths), dtype=bool)
        np.logical_or.at(in_kept, row, flat_c == col["first_candidate"][row])
    else:
        lengths = (col["fastest_candidate"] > 0).astype(np.int64)
        cand[s_row, e_row, t_row, 0] = col["fastest_candidate"]
        step[s_row, e_row, t_row, 0] = np.maximum(col["fastest_step"], 0)
        in_kept = col["first_candidate"] == col["fastest_candidate"]
    # The first candidate in grid order (the paper's answer for the cell), after the kept ones.
    add = (col["first_candidate"] > 0) & ~in_kept
    cand[s_row[add], e_row[add], t_row[add], lengths[add]] = col["first_candidate"][add]
    step[s_row[add], e_row[add], t_row[add], lengths[add]] = col["first_step"][add]
    origin = arm.base_axis[0]
    e_u, e_v = _plane_axes(arm.plane[1])
    meta = {"format": FORMAT, "identity": identity(arm, params, steps, _GridRecord(grid_description), tolerances),
            "arm_axis": arm_name, "n_joints": arm.n_joints, "resolution": float(resolution),
            "keep": keep if kept else 0, "list_length": L, "origin": origin.tolist(), "e_u": e_u.tolist(),
            "e_v": e_v.tolist(),
            "start_cells": starts.tolist(), "target_cells": targets.tolist(), "parts": parts_digest(parts),
            "rows": table.num_rows}
    return AtlasIndex(meta, cand, step)


@dataclass(frozen=True)
class _GridRecord:
    """A grid's description as the parts recorded it."""

    description: dict

    def describe(self) -> dict:
        return self.description


def _grid_count(description: dict, n: int) -> int:
    return int(description["values_per_entry"]) ** (n * n)


def _rows(cells: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The row of each (u, v) in the sorted unique ``cells``."""
    lo = min(cells[:, 0].min(), cells[:, 1].min())
    span = max(cells[:, 0].max(), cells[:, 1].max()) - lo + 1
    keys = (cells[:, 0] - lo) * span + (cells[:, 1] - lo)
    return np.searchsorted(keys, (u - lo) * span + (v - lo))


def _load_arm(name: str):
    """The arm of a sweep's ``arm`` column: the paper's, a robot name or a URDF path."""
    from dep_arm.kinematics import Arm, default_urdf_path

    if name == "paper":
        return Arm.from_urdf(default_urdf_path())
    from dep_arm.kinematics.robots import ROBOTS, resolve_robot

    if name in ROBOTS:
        d = resolve_robot(name)
        return Arm.from_urdf(d.urdf_path, ee_frame=d.ee_frame, package_dirs=list(d.package_dirs),
                             lock_off_chain=True)
    return Arm.from_urdf(name)


def open_atlas(folder: Path | str) -> AtlasIndex:
    """The index of the atlas folder ``folder``: loaded from ``folder/index/`` when it is there and
    was built from the parts now present, else built from the parts and saved there (kept in
    memory only when the folder cannot be written)."""
    from dep_arm.errors import OutputError

    folder = Path(folder)
    if not folder.is_dir():
        raise ParameterError("atlas", str(folder), "is not a folder; give the folder dep-arm atlas --out wrote")
    parts = folder / "parts"
    where = folder / INDEX
    if (where / "meta.json").exists():
        try:
            index = AtlasIndex.load(where)
            if not parts.is_dir() or index.meta.get("parts") == parts_digest(parts):
                return index
        except (OSError, ValueError, KeyError):
            pass  # an index of another format, or damaged: rebuilt below
    index = AtlasIndex.build(parts)
    try:
        index.save(where)
        return AtlasIndex.load(where)
    except (OSError, OutputError):
        return index
