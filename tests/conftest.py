import pytest

from drake_mm.robot.kinematics import MobileManipulatorKinematics


@pytest.fixture(scope="session")
def kinematics():
    return MobileManipulatorKinematics()
