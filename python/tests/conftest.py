"""Shared fixtures: the checkout, its scenes and the command-line tools built beside the
package (python/run-tests builds them)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("SHAPECUBE_ROOT", Path(__file__).resolve().parents[2]))
TOOLS = Path(
    os.environ.get("SHAPECUBE_TOOLS", Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release")
)
SCENES = ROOT / "scenes"


def tool(name: str) -> Path:
    """A binary of the workspace (in SHAPECUBE_TOOLS, else the release build); a missing one
    fails the test with the fix."""
    path = TOOLS / name
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo build --release --bin {name}`")
    return path


def run_tool(name: str, *args: str | os.PathLike[str]) -> str:
    """Runs a release binary and returns its standard output; a failure fails the test."""
    done = subprocess.run([tool(name), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        pytest.fail(f"{name} {' '.join(map(str, args))} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def resolved_scene(scene: Path) -> dict:
    """`render-scene --resolved`: the scene with its Sun direction and camera frame."""
    return json.loads(run_tool("render-scene", "--resolved", scene))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def sphere_scene() -> Path:
    return SCENES / "sphere-lambert-p030.toml"
