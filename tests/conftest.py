import pytest

from drake_mm.robot.kinematics import MobileManipulatorKinematics


@pytest.fixture(scope="session")
def kinematics():
    return MobileManipulatorKinematics()


@pytest.fixture(scope="session", autouse=True)
def chi_cache(tmp_path_factory):
    """Identified chi of users' models (drake_mm.robot.identification) kept in a folder
    of this test session, not in the user's cache (child processes inherit it)."""
    import os

    folder = tmp_path_factory.mktemp("drake_mm_cache")
    old = os.environ.get("DRAKE_MM_CACHE")
    os.environ["DRAKE_MM_CACHE"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("DRAKE_MM_CACHE", None)
    else:
        os.environ["DRAKE_MM_CACHE"] = old
