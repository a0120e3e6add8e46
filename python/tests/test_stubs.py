"""The type stubs match the compiled module (mypy's stubtest) and the package type-checks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import shapecube

PACKAGE = Path(shapecube.__file__).parent


def test_stubtest_of_the_compiled_module() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "shapecube._native", "--ignore-missing-stub"],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_package_type_checks(tmp_path: Path) -> None:
    assert (PACKAGE / "py.typed").is_file() and (PACKAGE / "_native.pyi").is_file()
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path), "-p", "shapecube"],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
