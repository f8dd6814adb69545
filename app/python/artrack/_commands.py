"""The commands ``pip install`` puts on PATH: ``artrack-batch`` and ``artrack-report`` run
scripts/batch.py and scripts/report.py, packaged unchanged in ``artrack/_tools/``, exactly as
``python3 scripts/batch.py ...`` would (their options, output and exit codes are theirs).

The one thing added: the batch runs the ``artrack`` executable installed beside these
commands, unless ``--artrack`` names one (the script's own default is the source tree's
build/, which an installed copy does not sit in)."""

import os
import runpy
import shutil
import sys

_TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_tools")


def _run(script, argv):
    path = os.path.join(_TOOLS, script)
    saved = sys.argv
    sys.argv = [saved[0] if saved else script, *argv]
    try:
        runpy.run_path(path, run_name="__main__")
    finally:
        sys.argv = saved
    return 0


def installed_artrack():
    """The ``artrack`` executable beside the running command (a virtual environment's or a
    prefix's bin/), else the first on PATH; None if there is none."""
    here = os.path.dirname(os.path.abspath(sys.argv[0])) if sys.argv and sys.argv[0] else ""
    for folder in (here, os.path.dirname(os.path.abspath(sys.executable))):
        candidate = os.path.join(folder, "artrack")
        if folder and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    return shutil.which("artrack")


def batch(argv=None):
    """``artrack-batch``: scripts/batch.py."""
    argv = list(sys.argv[1:] if argv is None else argv)
    named = any(a == "--artrack" or a.startswith("--artrack=") for a in argv)
    exe = None if named else installed_artrack()
    if exe is not None:
        argv = ["--artrack", exe, *argv]
    return _run("batch.py", argv)


def report(argv=None):
    """``artrack-report``: scripts/report.py."""
    return _run("report.py", list(sys.argv[1:] if argv is None else argv))
