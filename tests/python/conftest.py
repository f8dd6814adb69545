"""Shared set-up of the Python tests: the module under test (PYTHONPATH=build/python, set by
CTest), the CLI it is checked against, and the repository's data."""

import json
import os
import subprocess

import pytest

SOURCE_DIR = os.environ.get(
    "ARTRACK_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
EXECUTABLE = os.environ.get("ARTRACK_EXECUTABLE",
                            os.path.join(SOURCE_DIR, "build", "app", "artrack"))
DATA = os.path.join(SOURCE_DIR, "data")
SAMPLE = os.path.join(DATA, "sample")


def run_cli(args, stdin=None, cwd=None):
    return subprocess.run([EXECUTABLE, *args], input=stdin, capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def cli_solve(document):
    r = run_cli(["solve"], stdin=json.dumps(document))
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["results"]


@pytest.fixture
def cli():
    return run_cli
