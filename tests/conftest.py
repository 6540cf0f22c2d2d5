from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


@pytest.fixture
def studio_rig_path() -> Path:
    return CONFIGS / "studio.yaml"


@pytest.fixture(scope="session", autouse=True)
def footage_cache(tmp_path_factory):
    """The studio footage that demo and play --studio render ahead goes to a folder of
    the test run, not the user's cache."""
    import os

    old = os.environ.get("KICKCAP_CACHE")
    os.environ["KICKCAP_CACHE"] = str(tmp_path_factory.mktemp("kickcap-cache"))
    yield
    if old is None:
        os.environ.pop("KICKCAP_CACHE", None)
    else:
        os.environ["KICKCAP_CACHE"] = old
