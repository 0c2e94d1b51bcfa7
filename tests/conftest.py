import numpy as np
import pytest


@pytest.fixture(scope="session")
def arm():
    """The paper's 2-DOF planar arm (urdf/planar_2dof)."""
    from dep_arm.kinematics import Arm, default_urdf_path

    return Arm.from_urdf(default_urdf_path())


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def full_disk(tmp_path):
    """A factory of real full file systems: ``full_disk(free)`` mounts a 256 KiB tmpfs under tmp_path and
    fills it to ``free`` bytes, so writes fail with ENOSPC as on a real full disk (not a simulated error).
    Skipped, with the reason, where this process may not mount (it needs root, or CAP_SYS_ADMIN)."""
    import os
    import shutil
    import subprocess

    mounted = []

    def make(free: int = 0, name: str = "full"):
        folder = tmp_path / name
        folder.mkdir()
        if shutil.which("mount") is None:
            pytest.skip("no mount command here: cannot make a real full disk")
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"mounting a tmpfs is not permitted here ({done.stderr.strip() or done.returncode})")
        mounted.append(folder)
        filler = folder / "filler"
        with open(filler, "wb") as f:
            try:
                f.write(b"\0" * max(0, shutil.disk_usage(folder).free - free))
            except OSError:
                pass
        os.sync()
        return folder

    yield make
    for folder in mounted:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)
