import pytest

from drake_mm.kinematics import MobileManipulatorKinematics


@pytest.fixture(scope="session")
def kinematics():
    return MobileManipulatorKinematics()
