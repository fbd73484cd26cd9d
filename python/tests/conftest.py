"""Shared fixtures: the `tabletop` binary the Rust build made, for comparisons with the CLI."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def tabletop_binary() -> Path:
    """The release binary of the workspace's build (the test command builds it first)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "release" / "tabletop"
    if not binary.exists():
        found = shutil.which("tabletop")
        if found is None:
            raise RuntimeError(
                f"{binary} is missing: build it with `cargo build --release` (the README's test command does)"
            )
        binary = Path(found)
    return binary


@pytest.fixture(scope="session")
def cli():
    binary = tabletop_binary()

    def run(*args: str) -> str:
        done = subprocess.run([str(binary), *args], cwd=REPO, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO
