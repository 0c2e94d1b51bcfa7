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
