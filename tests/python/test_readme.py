"""The README's Python example runs as it stands from the repository root (PYTHONPATH as the
README says), and prints what it promises."""

import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR


def test_readme_python_example_runs_from_the_repository_root():
    text = open(os.path.join(SOURCE_DIR, "README.md")).read()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no ```python block"
    example = blocks[0]
    assert len([l for l in example.splitlines() if l.strip()]) <= 10
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.dirname(os.path.dirname(__import__("artrack").__file__))
    r = subprocess.run([sys.executable, "-c", example], cwd=SOURCE_DIR, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith("ok "), r.stdout
