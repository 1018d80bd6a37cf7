"""Shared fixtures: the repository's root, the LWR and Panda paths, the `scene` binary."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LWR = ROOT / "robots" / "lwr4.urdf"
PANDA = ROOT / "robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf"
CASE2 = ROOT / "scenes" / "case2_engine_msr.toml"


@pytest.fixture(scope="session")
def scene_bin():
    """The command line `scene` of this checkout: $NULLSPACE_SCENE_BIN, or built by cargo
    (`cargo build --release --bin scene`, a no-op after the README's commands)."""
    given = os.environ.get("NULLSPACE_SCENE_BIN")
    if given:
        return given
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("no cargo on PATH and no NULLSPACE_SCENE_BIN: cannot build `scene`")
    subprocess.run(
        [cargo, "build", "--release", "--quiet", "--bin", "scene"], cwd=ROOT, check=True
    )
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    return str(Path(target) / "release" / "scene")
