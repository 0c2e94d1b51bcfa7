"""A sweep's folder: one Parquet part per finished task under ``DIR/parts/`` and ``DIR/manifest.json``.

A part is written under a hidden temporary name in the same folder, flushed to disk (fsync) and
renamed, so a killed sweep leaves either the whole part or none under its final name
``parts/<task key>.parquet`` (a leftover hidden temporary is removed by the next run, and readers
skip hidden files). A name is not proof: a copy cut short, a disk that lied about a sync or a hand
that edited the file leave a damaged part under it. So a part counts as done only once it is
verified (:meth:`SweepStore.check_part`): its Parquet footer reads, its row count is the one its task
recorded, and its bytes have the sha256 the manifest recorded when it was written (or, when the
manifest has none, every column decodes). A damaged part is removed and its task run again.

The parts are the truth about what is done; the manifest (the spec, the versions, per-task status,
timings and checksums) is rewritten whole, atomically, merged with what the folder holds (never a
stale copy over a newer one), and rebuilt from the parts when it is missing or damaged.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

from dep_arm.errors import DepArmError

PARTS, MANIFEST = "parts", "manifest.json"
#: The manifest's format: a resumed sweep refuses a folder of another format.
FORMAT = 1
#: The part metadata key holding the task's record (JSON).
PART_KEY = b"dep_arm.task"


class SweepFolderError(DepArmError):
    """The sweep's folder cannot be used for this spec (another spec's results, not a sweep folder)."""


class ManifestDamaged(SweepFolderError):
    """manifest.json exists but is not a readable manifest (a sweep rebuilds it from the parts)."""


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _manifest_problem(manifest: dict) -> str | None:
    """What makes a parsed manifest unusable (a hand edit, another program's file), or None."""
    if not isinstance(manifest.get("spec"), dict) or not isinstance(manifest["spec"].get("kind"), str):
        return "no spec with a kind"
    if not isinstance(manifest.get("spec_digest"), str):
        return "no spec_digest"
    tasks = manifest.get("tasks")
    if not isinstance(tasks, dict) or not all(isinstance(e, dict) for e in tasks.values()):
        return "tasks is not a table of task records"
    if not isinstance(manifest.get("runs", []), list) or not isinstance(manifest.get("versions", {}), dict):
        return "runs or versions has the wrong form"
    return None


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def versions() -> dict:
    """The versions that decide the results (and the run), for the manifest."""
    import numba
    import numpy
    import pyarrow

    import dep_arm

    out = {"dep_arm": dep_arm.__version__, "python": platform.python_version(), "numpy": numpy.__version__,
           "numba": numba.__version__, "pyarrow": pyarrow.__version__, "machine": platform.machine()}
    try:
        from importlib.metadata import version

        out["ray"] = version("ray")
    except Exception:  # ray missing: the status command runs without it
        out["ray"] = None
    return out


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems cannot sync a folder; the rename is still atomic
        pass
    finally:
        os.close(fd)


def _synced(write):
    """``write(tmp)``, then the temporary file flushed to disk before it is renamed."""
    def run(tmp: Path) -> None:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)

    return run


class SweepStore:
    """The files of one sweep folder ``out``."""

    def __init__(self, out: Path | str):
        self.out = Path(out)
        self.parts = self.out / PARTS
        self.manifest_path = self.out / MANIFEST

    def part_path(self, key: str) -> Path:
        return self.parts / f"{key}.parquet"

    def done_keys(self) -> set[str]:
        """Keys of the tasks whose part is complete (its final name exists)."""
        if not self.parts.is_dir():
            return set()
        return {p.name[:-len(".parquet")] for p in self.parts.iterdir()
                if p.name.endswith(".parquet") and not p.name.startswith(".")}

    def remove_partials(self) -> int:
        """Remove the hidden temporaries a killed run left; how many there were."""
        if not self.parts.is_dir():
            return 0
        left = [p for p in self.parts.iterdir() if p.name.startswith(".") and ".partial" in p.name]
        for p in left:
            p.unlink(missing_ok=True)
        return len(left)

    def write_part(self, key: str, table, record: dict) -> Path:
        """The task's rows, with ``record`` (its timing) in the part's metadata, written atomically.

        Raises:
            OutputError: the part could not be written (a full disk); nothing is left under its name.
        """
        import pyarrow.parquet as pq

        from dep_arm._files import atomic_write

        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               PART_KEY: json.dumps(record).encode()})
        digest = {}

        def write(tmp: Path) -> None:
            pq.write_table(table, tmp)
            digest["sha256"] = file_sha256(tmp)

        path = atomic_write(self.part_path(key), _synced(write))
        _fsync_folder(self.parts)
        record["sha256"] = digest["sha256"]
        return path

    def check_part(self, key: str, entry: dict | None = None) -> str | None:
        """None when the part of ``key`` is whole, else why not (one phrase).

        Whole: its footer reads, it has the rows its own record says, and its sha256 is the
        manifest's (``entry["sha256"]``) or, without one, every column decodes.
        """
        import pyarrow.parquet as pq

        path = self.part_path(key)
        try:
            meta = pq.read_metadata(path)
            record = json.loads((meta.metadata or {}).get(PART_KEY, b"{}"))
            rows = record.get("rows") if isinstance(record, dict) else None
            if rows is not None and rows != meta.num_rows:
                return f"it holds {meta.num_rows} rows where its task wrote {rows}"
            expected = (entry or {}).get("sha256")
            if expected is not None:
                if file_sha256(path) != expected:
                    return "its bytes differ from those written (sha256)"
            elif pq.read_table(path).num_rows != meta.num_rows:
                return "its columns do not hold its rows"
        except (OSError, ValueError, TypeError) as error:  # pyarrow's ArrowInvalid is a ValueError
            return f"it cannot be read ({str(error).splitlines()[0] if str(error) else type(error).__name__})"
        return None

    def part_record(self, key: str) -> dict:
        """The record a part was written with ({} when it has none or cannot be read)."""
        import pyarrow.parquet as pq

        try:
            meta = pq.read_schema(self.part_path(key)).metadata or {}
            return json.loads(meta.get(PART_KEY, b"{}"))
        except (OSError, ValueError):
            return {}

    def read_manifest(self) -> dict | None:
        """The manifest, None when the folder has none; SweepFolderError when it is damaged or not one of ours
        (:class:`ManifestDamaged`: a sweep can rebuild it from its parts)."""
        if not self.manifest_path.exists():
            return None
        try:
            manifest = json.loads(self.manifest_path.read_bytes().decode("utf-8"))
        except (OSError, ValueError) as error:  # UnicodeDecodeError is a ValueError
            raise ManifestDamaged(f"{str(self.manifest_path)!r} cannot be read as a sweep manifest "
                                  f"({str(error)[:120]})") from None
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise ManifestDamaged(f"{str(self.manifest_path)!r} is not a dep_arm sweep manifest of format {FORMAT}")
        problem = _manifest_problem(manifest)
        if problem:
            raise ManifestDamaged(f"{str(self.manifest_path)!r} is damaged ({problem})")
        return manifest

    def part_keys(self) -> list[str]:
        """Every part's key (its file name), whether or not it is whole."""
        return sorted(self.done_keys())

    def write_manifest(self, manifest: dict) -> None:
        """manifest.json, whole or not at all (OutputError when it cannot be written)."""
        from dep_arm._files import atomic_write
        from dep_arm.strict_json import strict_json

        merged = self._merged(manifest)
        text = strict_json(merged, indent=1) + "\n"
        atomic_write(self.manifest_path, _synced(lambda tmp: tmp.write_text(text)))

    def _merged(self, manifest: dict) -> dict:
        """``manifest`` merged with the one on disk: a task done there whose part exists stays done, and
        its runs stay listed, so a copy that went stale meanwhile never undoes what another run finished."""
        try:
            disk = self.read_manifest()
        except SweepFolderError:
            return manifest
        if disk is None or disk.get("spec_digest") != manifest.get("spec_digest"):
            return manifest
        present = self.done_keys()
        tasks = manifest["tasks"]
        for key, theirs in disk["tasks"].items():
            ours = tasks.get(key)
            if theirs.get("status") == "done" and key in present and (ours is None or ours.get("status") != "done"):
                tasks[key] = theirs
        mine = {run.get("id") for run in manifest.get("runs", [])}
        extra = [run for run in disk.get("runs", []) if isinstance(run, dict) and run.get("id") not in mine]
        if extra:
            manifest["runs"] = sorted(extra + manifest.get("runs", []), key=lambda run: str(run.get("started")))
        return manifest


def spec_differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    """The dotted keys whose values differ between two normalised specs, each as 'key: old → new'."""
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += spec_differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}: {json.dumps(a)} → {json.dumps(b)}")
    return out


def new_manifest(spec, keys) -> dict:
    return {"format": FORMAT, "spec_digest": spec.digest, "spec": spec.to_json(), "versions": versions(),
            "created": utc_now(), "tasks": {k: {"status": "pending", "attempts": 0} for k in keys}}


def open_sweep(out: Path, spec, tasks, notice: Callable[[str], None] | None = None) -> tuple[SweepStore, dict]:
    """The store of ``out`` and its manifest for ``spec``: new, or the existing one reconciled with the
    parts: done exactly where a part is whole (:meth:`SweepStore.check_part`; a damaged one is removed,
    said in one line to ``notice``, and run again), and rebuilt from the parts when missing or damaged.

    Raises:
        SweepFolderError: ``out`` holds a sweep of another spec (the message says what changed), or parts
            that are no task of this spec.
    """
    notice = notice or (lambda line: None)
    store = SweepStore(out)
    keys = [t.key for t in tasks]
    try:
        manifest = store.read_manifest()
    except ManifestDamaged as error:
        manifest, damaged = None, str(error)
    else:
        damaged = None
    if manifest is None:
        parts = store.part_keys() if store.parts.is_dir() else []
        strangers = sorted(set(parts) - set(keys))
        if strangers:
            raise SweepFolderError(f"{str(store.parts)!r} holds {len(strangers)} part(s) that are no task of this "
                                   f"spec (e.g. {strangers[0]}) and {store.manifest_path.name} is "
                                   f"{'damaged' if damaged else 'missing'}: another spec's sweep; give another --out")
        manifest = new_manifest(spec, keys)
        if parts or damaged:
            notice(f"sweep: {store.manifest_path.name} was {'damaged' if damaged else 'missing'}; rebuilt from the "
                   f"{len(parts)} part(s) in {store.parts}")
    elif manifest.get("spec_digest") != spec.digest:
        changes = spec_differences(manifest.get("spec", {}), spec.to_json())
        raise SweepFolderError(
            f"{str(out)!r} holds a sweep of another spec, so it cannot resume there (changed: "
            f"{'; '.join(changes) or 'the spec digest'}); give another --out, or re-run the spec it was made with")
    store.remove_partials()
    present = store.done_keys()
    records = manifest["tasks"]
    for key in keys:
        entry = records.setdefault(key, {"status": "pending", "attempts": 0})
        if key not in present:
            if entry.get("status") == "done":  # a part removed by hand: run it again
                entry.update(status="pending")
            continue
        problem = store.check_part(key, entry if entry.get("status") == "done" else None)
        if problem is not None:
            notice(f"sweep: part {store.part_path(key).name} is damaged ({problem}); it will be recomputed")
            store.part_path(key).unlink(missing_ok=True)
            entry.pop("sha256", None)
            entry.update(status="pending")
        else:
            if entry.get("status") != "done":
                entry.update(store.part_record(key), status="done")
                entry.pop("error", None)
            entry.setdefault("sha256", file_sha256(store.part_path(key)))
    return store, manifest


def counts(manifest: dict) -> dict:
    """Tasks by status: done, failed, pending (running ones count as pending)."""
    out = {"done": 0, "failed": 0, "pending": 0}
    for entry in manifest["tasks"].values():
        status = entry.get("status")
        out[status if status in ("done", "failed") else "pending"] += 1
    return out


def folder_status(folder: Path | str) -> dict:
    """How far the sweep in ``folder`` is, judged by its parts (each verified as a resumed sweep does):
    counts by status, the failed tasks' records, and the damaged parts (which a re-run recomputes).

    Raises:
        SweepFolderError: no manifest (a re-run with its spec rebuilds it from the parts), or a damaged one.
    """
    store = SweepStore(folder)
    try:
        manifest = store.read_manifest()
    except ManifestDamaged as error:
        raise SweepFolderError(f"{error}; re-running the sweep with its spec rebuilds it from the parts") from None
    if manifest is None:
        parts = len(store.part_keys())
        raise SweepFolderError(f"{str(folder)!r} has no {MANIFEST}: not a sweep folder" + (
            f" (it has {parts} part(s): re-running the sweep with its spec rebuilds the manifest)" if parts else ""))
    present, damaged = store.done_keys(), []
    for key, entry in manifest["tasks"].items():  # the parts are the truth; the manifest may lag a running sweep
        if key in present:
            problem = store.check_part(key, entry if entry.get("status") == "done" else None)
            if problem is None:
                entry["status"] = "done"
                continue
            damaged.append((key, problem))
        if entry.get("status") in ("done", "running"):
            entry["status"] = "pending"
    return {"manifest": manifest, "counts": counts(manifest), "damaged": damaged,
            "failed": {k: e for k, e in manifest["tasks"].items() if e.get("status") == "failed"}}
