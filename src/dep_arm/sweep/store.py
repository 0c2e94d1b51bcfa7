"""A sweep's folder: one Parquet part per finished task under ``DIR/parts/`` and ``DIR/manifest.json``.

A part is complete if and only if its final name ``parts/<task key>.parquet`` exists: it is written
under a hidden temporary name in the same folder, flushed to disk (fsync) and renamed, so a killed
sweep leaves either the whole part or none under that name (a leftover hidden temporary is removed
by the next run, and readers skip hidden files). The parts are the truth about what is done; the
manifest (the spec, the versions, per-task status and timings) is rewritten whole, atomically, and
reconciled with the parts when a sweep resumes: a part's own metadata carries its task's timing.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

from dep_arm.errors import DepArmError

PARTS, MANIFEST = "parts", "manifest.json"
#: The manifest's format: a resumed sweep refuses a folder of another format.
FORMAT = 1
#: The part metadata key holding the task's record (JSON).
PART_KEY = b"dep_arm.task"


class SweepFolderError(DepArmError):
    """The sweep's folder cannot be used for this spec (another spec's results, not a sweep folder)."""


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
        path = atomic_write(self.part_path(key), _synced(lambda tmp: pq.write_table(table, tmp)))
        _fsync_folder(self.parts)
        return path

    def part_record(self, key: str) -> dict:
        """The record a part was written with ({} when it has none or cannot be read)."""
        import pyarrow.parquet as pq

        try:
            meta = pq.read_schema(self.part_path(key)).metadata or {}
            return json.loads(meta.get(PART_KEY, b"{}"))
        except (OSError, ValueError):
            return {}

    def read_manifest(self) -> dict | None:
        """The manifest, None when the folder has none; SweepFolderError when it is not one of ours."""
        if not self.manifest_path.exists():
            return None
        try:
            manifest = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as error:
            raise SweepFolderError(f"{str(self.manifest_path)!r} cannot be read as a sweep manifest ({error}); "
                                   "give another --out") from None
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise SweepFolderError(f"{str(self.manifest_path)!r} is not a dep_arm sweep manifest of format {FORMAT}; "
                                   "give another --out")
        return manifest

    def write_manifest(self, manifest: dict) -> None:
        """manifest.json, whole or not at all (OutputError when it cannot be written)."""
        from dep_arm._files import atomic_write
        from dep_arm.strict_json import strict_json

        text = strict_json(manifest, indent=1) + "\n"
        atomic_write(self.manifest_path, _synced(lambda tmp: tmp.write_text(text)))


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


def open_sweep(out: Path, spec, tasks) -> tuple[SweepStore, dict]:
    """The store of ``out`` and its manifest for ``spec``: new, or the existing one reconciled with the
    parts (done exactly where a part exists; its timing from the part when the manifest missed it).

    Raises:
        SweepFolderError: ``out`` holds a sweep of another spec (the message says what changed), or parts
            without a manifest.
    """
    store = SweepStore(out)
    manifest = store.read_manifest()
    keys = [t.key for t in tasks]
    if manifest is None:
        if store.parts.exists():
            raise SweepFolderError(f"{str(store.parts)!r} exists but {str(store.manifest_path)!r} does not: not a "
                                   "sweep folder this command wrote; give another --out")
        manifest = {"format": FORMAT, "spec_digest": spec.digest, "spec": spec.to_json(), "versions": versions(),
                    "created": utc_now(), "tasks": {k: {"status": "pending", "attempts": 0} for k in keys}}
    elif manifest.get("spec_digest") != spec.digest:
        changes = spec_differences(manifest.get("spec", {}), spec.to_json())
        raise SweepFolderError(
            f"{str(out)!r} holds a sweep of another spec, so it cannot resume there (changed: "
            f"{'; '.join(changes) or 'the spec digest'}); give another --out, or re-run the spec it was made with")
    store.remove_partials()
    done = store.done_keys()
    records = manifest["tasks"]
    for key in keys:
        entry = records.setdefault(key, {"status": "pending", "attempts": 0})
        if key in done and entry.get("status") != "done":
            entry.update(store.part_record(key), status="done")
        elif key not in done and entry.get("status") == "done":  # a part removed by hand: run it again
            entry.update(status="pending")
    return store, manifest


def counts(manifest: dict) -> dict:
    """Tasks by status: done, failed, pending (running ones count as pending)."""
    out = {"done": 0, "failed": 0, "pending": 0}
    for entry in manifest["tasks"].values():
        status = entry.get("status")
        out[status if status in ("done", "failed") else "pending"] += 1
    return out
