from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


@pytest.fixture
def studio_rig_path() -> Path:
    return CONFIGS / "studio.yaml"
