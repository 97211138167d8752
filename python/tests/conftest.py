import os
import subprocess
import sys
from pathlib import Path

import pytest

# The package from this checkout, not an installed copy.
PYTHON_DIR = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PYTHON_DIR))
SOURCE_DIR = Path(os.environ.get("HMCRAD_SOURCE_DIR", PYTHON_DIR.parent))


def hmcrad_binary() -> str:
    b = os.environ.get("HMCRAD_BINARY", str(SOURCE_DIR / "build" / "release" / "hmcrad"))
    if not Path(b).exists():
        pytest.fail(f"{b}: no hmcrad program; build it or set HMCRAD_BINARY")
    return b


def run_scene(out: Path, scene: str = "scene1", *args: str) -> Path:
    cmd = [hmcrad_binary(), "run", str(SOURCE_DIR / "config" / f"{scene}.toml"), "--out", str(out), "-q", *args]
    subprocess.run(cmd, check=True)
    return out


@pytest.fixture(scope="session")
def scene1_result(tmp_path_factory) -> Path:
    """scene1, 2 x 10^4 photons, the default method."""
    return run_scene(tmp_path_factory.mktemp("r") / "scene1.h5", "scene1", "--photons", "20000")


@pytest.fixture(scope="session")
def triangles_result(tmp_path_factory) -> Path:
    """scene2 with triangle patches, 2 x 10^4 photons."""
    return run_scene(tmp_path_factory.mktemp("t") / "tri.h5", "scene2-triangles", "--photons", "20000")
