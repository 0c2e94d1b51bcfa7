"""dep_arm installs like any package: a wheel holds every module and the bundled URDFs, and the
installed command finds the paper's arm from any directory, outside the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def test_the_explicit_package_list_names_every_package():
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    source = REPO / "src"
    found = {".".join(p.parent.relative_to(source).parts) for p in (source / "dep_arm").rglob("__init__.py")}
    assert set(config["packages"]) == found | {"dep_arm.urdf", "dep_arm_cli"}
    assert config["package-dir"]["dep_arm.urdf"] == "urdf"
    # The application is its own top-level folder, a package of its own with nothing nested.
    assert config["package-dir"]["dep_arm_cli"] == "cli"
    assert [p.parent for p in (REPO / "cli").rglob("__init__.py")] == [REPO / "cli"]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh virtual environment holding the wheel built from this checkout; the dependencies are
    borrowed from the running environment (a .pth line), so nothing is downloaded but the build
    backend."""
    root = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(root), str(REPO)],
                           capture_output=True, text=True)
    if build.returncode != 0:
        pytest.fail(f"pip wheel failed:\n{build.stderr[-2000:]}")
    wheel = next(root.glob("dep_arm-*.whl"))
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.check_output([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                                        text=True).strip())
    # The running environment's packages (numpy, pin, rerun, …) after the new venv's own, with their
    # .pth files (Pinocchio's cmeel prefix); the wheel's dep_arm still comes first on the path (the
    # test checks where it was imported from).
    (site / "borrowed.pth").write_text(f"import site; site.addsitedir({sysconfig.get_path('purelib')!r})\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--quiet",
                    str(wheel)], check=True)
    return venv, wheel


def test_the_wheel_holds_the_bundled_urdfs(installed):
    import zipfile

    _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"dep_arm/urdf/planar_2dof/planar_2dof.urdf", "dep_arm/urdf/planar_3dof/planar_3dof.urdf",
            "dep_arm_cli/__init__.py", "dep_arm_cli/__main__.py", "dep_arm/engine/simd/reach.py"} <= names


def test_the_installed_command_finds_the_papers_arm_outside_the_checkout(installed, tmp_path):
    venv, _ = installed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    command = venv / "bin" / "dep-arm"
    where = subprocess.run([venv / "bin" / "python", "-c", "import dep_arm; print(dep_arm.__file__)"],
                           capture_output=True, text=True, cwd=tmp_path, env=env, check=True).stdout.strip()
    assert Path(where).is_relative_to(venv) and not Path(where).is_relative_to(REPO)
    arm = subprocess.run([command, "arm", "--json"], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert arm.returncode == 0, arm.stderr
    urdf = Path(json.loads(arm.stdout)["urdf"])
    assert urdf.is_relative_to(venv) and urdf.name == "planar_2dof.urdf"
    # The scalar engine compiles in seconds; the search itself is the paper's (first hit at 36).
    reach = subprocess.run([command, "reach", "--start", "0.6,0.3", "--target", "0.3,0.6", "--engine", "scalar",
                            "--steps", "2000", "--no-record", "--json"], capture_output=True, text=True, cwd=tmp_path,
                           env=env)
    assert reach.returncode == 0, reach.stderr
    out = json.loads(reach.stdout)
    assert out["found"] and Path(out["urdf"]).is_relative_to(venv)
