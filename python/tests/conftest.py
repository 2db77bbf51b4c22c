"""Shared fixtures: the first built-in house, its episodes and the `rememnav` binary."""

import os
import pathlib

import pytest

import rememnav

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def episodes():
    """The 50 built-in episodes of built-in house 1."""
    return rememnav.builtin_episodes(seeds=[1])


@pytest.fixture(scope="session")
def scene():
    """Built-in house 1 (builtin-01)."""
    return rememnav.Scene.builtin(1)


@pytest.fixture(scope="session")
def cli():
    """The `rememnav` binary that scripts/test built (REMEMNAV_CLI, else target/debug/rememnav)."""
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    path = pathlib.Path(os.environ.get("REMEMNAV_CLI", os.path.join(target, "debug", "rememnav")))
    if not path.is_file():
        pytest.fail(f"the rememnav binary is needed to compare with the CLI: build it with "
                    f"`cargo build -p rememnav` or set REMEMNAV_CLI (looked for {path})")
    return path
