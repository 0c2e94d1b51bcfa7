"""What an atlas was made for, and the refusal of an atlas made for something else.

An atlas' candidates are answers for one arm, one set of DEP parameters (eqs 6-8), one rollout
length, one C0 grid and its tolerances ε. Asked about anything else it would still propose
candidates (each is verified before it is reported), but they would answer another question, so
it is refused with one line naming the first difference.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.errors import DepArmError

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.params import DepParams

#: The DEP parameters an atlas records, in the order a refusal names them.
DEP_FIELDS = ("kappa", "tau", "rho", "h", "c_reset")


class AtlasMismatchError(DepArmError):
    """The atlas was made for another arm, other DEP parameters, rollout length, grid or ε (the
    CLI exits 2: the user asked a question this atlas does not answer)."""


def arm_fingerprint(arm: Arm) -> str:
    """A digest of what the kernels see of the arm: its kinematic chain (joint origins, rotations,
    axes, the ee offset) and joint limits, 16 hex digits. The same URDF under another name or
    with other comments has the same fingerprint; a moved joint, another limit does not."""
    from dep_arm.engine.arguments import chain_arrays

    digest = hashlib.sha256()
    for array in (*chain_arrays(arm.chain), arm.lower, arm.upper):
        a = np.ascontiguousarray(array)
        digest.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    digest.update(arm.ee_frame.encode())
    return digest.hexdigest()[:16]


def identity(arm: Arm, params: DepParams, steps: int, grid, tolerances) -> dict:
    """The record an atlas index keeps (JSON values)."""
    return {"arm": {"urdf": arm.urdf_path.name, "ee_frame": arm.ee_frame, "fingerprint": arm_fingerprint(arm)},
            "params": {name: getattr(params, name) for name in DEP_FIELDS},
            "steps": int(steps), "grid": grid.describe(), "tolerances": [float(t) for t in tolerances]}


def check_identity(recorded: dict, arm: Arm, params: DepParams, steps: int, grid, tolerance: float,
                   where: str) -> None:
    """AtlasMismatchError naming the first difference between the atlas ``recorded`` (found at
    ``where``) and the question asked: arm, DEP parameters, rollout length, grid, then ε."""
    asked = identity(arm, params, steps, grid, [tolerance])
    a, b = recorded["arm"], asked["arm"]
    if a["fingerprint"] != b["fingerprint"]:
        raise AtlasMismatchError(
            f"the atlas {where} was made for another arm ({a['urdf']}, ee frame {a['ee_frame']}, kinematic "
            f"fingerprint {a['fingerprint']}), not this one ({b['urdf']}, ee frame {b['ee_frame']}, "
            f"{b['fingerprint']}); build an atlas for this arm or search without --atlas")
    for name in DEP_FIELDS:
        old, new = recorded["params"][name], asked["params"][name]
        if not _same(old, new):
            raise AtlasMismatchError(f"the atlas {where} was made with DEP {name} = {old!r}, not {new!r}; give "
                                     f"--{name.replace('_', '-')} {old!r} or search without --atlas")
    if recorded["steps"] != asked["steps"]:
        raise AtlasMismatchError(f"the atlas {where} was made with rollouts of {recorded['steps']:,} steps, not "
                                 f"{asked['steps']:,}; give --steps {recorded['steps']} or search without --atlas")
    if recorded["grid"] != asked["grid"]:
        raise AtlasMismatchError(f"the atlas {where} was made on the C0 grid {recorded['grid']}, not "
                                 f"{asked['grid']}; give that grid or search without --atlas")
    if not any(_same(t, float(tolerance)) for t in recorded["tolerances"]):
        shown = ", ".join(f"{t:g}" for t in recorded["tolerances"])
        raise AtlasMismatchError(f"the atlas {where} was made for ε = {shown} m, not {tolerance:g} m; give "
                                 f"--tolerance {recorded['tolerances'][0]:g} or search without --atlas")


def _same(a, b) -> bool:
    """Equal as the kernels would see them (exactly: DEP is chaotic, so 2.5 and 2.5000001 differ)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return bool(a) == bool(b) and isinstance(a, bool) == isinstance(b, bool)
    return float(a) == float(b)
