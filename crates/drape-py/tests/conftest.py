"""Shared fixtures: the repository's paths and the command-line binary to compare against."""

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def cli() -> str:
    """The `drape` binary: $DRAPE_CLI (CI sets it, and then it must exist), else a build in
    target/, else the test is skipped with the command that builds one."""
    given = os.environ.get("DRAPE_CLI")
    if given:
        path = pathlib.Path(given)
        if not path.is_absolute():
            path = REPO / path
        assert path.is_file(), f"DRAPE_CLI={given} does not exist"
        return str(path)
    for profile in ("release", "debug"):
        candidate = REPO / "target" / profile / "drape"
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("drape")
    if found:
        return found
    pytest.skip("no drape binary: run `cargo build` (or set DRAPE_CLI)")


def run_cli(cli: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([cli, *args], capture_output=True, text=True, env={**os.environ, "CI": "true"})
