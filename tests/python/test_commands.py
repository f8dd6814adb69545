"""The commands `pip install .` installs, artrack-batch and artrack-report: scripts/batch.py and
scripts/report.py packaged unchanged and run as the scripts run, the batch pointed at the
artrack installed beside it. (tests/python/venv_install.sh runs the installed commands.)"""

import filecmp
import os
import runpy
import stat
import subprocess
import sys

import pytest

import artrack
from artrack import _commands
from conftest import SOURCE_DIR, run_cli

TOOLS = os.path.join(os.path.dirname(artrack.__file__), "_tools")


def test_the_packaged_scripts_are_the_scripts():
    for name in ("batch.py", "report.py"):
        assert filecmp.cmp(os.path.join(TOOLS, name), os.path.join(SOURCE_DIR, "scripts", name),
                           shallow=False), name


def test_artrack_report_writes_what_scripts_report_writes(tmp_path):
    r = run_cli(["overlay", "--no-progress", "--frames", "0:20", "--out", str(tmp_path / "o.mp4"),
                 "--poses", str(tmp_path / "poses.csv"), "--timing", str(tmp_path / "t.json")])
    assert r.returncode == 0, r.stderr
    script = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "scripts", "report.py"),
                             str(tmp_path / "t.json"), "--out-dir", str(tmp_path / "a")],
                            capture_output=True, text=True, timeout=300)
    assert script.returncode == 0, script.stderr
    assert _commands.report([str(tmp_path / "t.json"), "--out-dir", str(tmp_path / "b")]) == 0
    assert sorted(os.listdir(tmp_path / "a")) == sorted(os.listdir(tmp_path / "b"))
    assert "stages.png" in os.listdir(tmp_path / "b")
    assert (tmp_path / "a/summary.txt").read_text() == (tmp_path / "b/summary.txt").read_text()
    # Its errors are the script's.
    with pytest.raises(SystemExit, match="missing.json: cannot read timing report"):
        _commands.report([str(tmp_path / "missing.json")])


def test_artrack_batch_runs_the_artrack_installed_beside_it(tmp_path, monkeypatch):
    bin_dir = tmp_path / "venv/bin"
    bin_dir.mkdir(parents=True)
    exe = bin_dir / "artrack"
    exe.write_text("#!/bin/sh\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    seen = []

    def run_path(path, run_name):
        seen.append((os.path.basename(path), run_name, list(sys.argv)))

    monkeypatch.setattr(runpy, "run_path", run_path)
    monkeypatch.setattr(sys, "argv", [str(bin_dir / "artrack-batch"), "m.jsonl", "--out-dir", "o"])
    _commands.batch()
    assert seen[-1] == ("batch.py", "__main__", [str(bin_dir / "artrack-batch"), "--artrack",
                                                 str(exe), "m.jsonl", "--out-dir", "o"])
    # One the user names is the one run.
    _commands.batch(["m.jsonl", "--artrack=/opt/artrack"])
    assert seen[-1][2][1:] == ["m.jsonl", "--artrack=/opt/artrack"]
    assert sys.argv[0] == str(bin_dir / "artrack-batch")  # restored


def test_artrack_batch_help_is_the_scripts(capsys):
    with pytest.raises(SystemExit) as e:
        _commands.batch(["--help"])
    assert e.value.code == 0
    ours = capsys.readouterr().out
    script = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "scripts", "batch.py"),
                             "--help"], capture_output=True, text=True, timeout=120)
    # The same text but for the program's name argparse prints.
    strip = lambda text: text.split("\n", 1)[1]  # noqa: E731
    assert strip(ours) == strip(script.stdout)
    assert "--out-dir" in ours and "--artrack" in ours
