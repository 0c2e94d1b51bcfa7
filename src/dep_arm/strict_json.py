"""JSON that every strict parser reads: what ``--json`` prints and the results files hold, and the
canonical text of a value that digests are taken of."""

from __future__ import annotations

import json
import math
import os


def strict_json(obj, indent: int | None = None) -> str:
    """JSON that every strict parser reads: a non-finite number becomes null, and the object gains
    ``"undefined": {path: reason}`` saying which values had no finite value and why. numpy values
    become lists and numbers, paths strings."""
    undefined: dict[str, str] = {}

    def clean(value, path):
        if isinstance(value, float) and not math.isfinite(value):
            undefined[path] = "infinite: no candidate was scored" if math.isinf(value) else "not a number"
            return None
        if isinstance(value, dict):
            return {k: clean(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{path}[{i}]") for i, v in enumerate(value)]
        if hasattr(value, "tolist"):  # numpy scalars and arrays
            return clean(value.tolist(), path)
        if isinstance(value, os.PathLike):
            return os.fspath(value)
        return value

    out = clean(obj, "")
    if undefined and isinstance(out, dict):
        out["undefined"] = {**out.get("undefined", {}), **undefined}
    return json.dumps(out, allow_nan=False, indent=indent)


def canonical_json(value) -> str:
    """One text per value (sorted keys, no spaces, no NaN): what a sweep's digests and task keys hash."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
