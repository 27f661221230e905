"""The README's Python example runs as written and does what it says."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _example() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"### A whole example.*?```python\n(.*?)```", text, re.S)
    assert m, "the README's whole example is missing"
    return m.group(1)


def test_the_whole_example_runs(tmp_path):
    (tmp_path / "example.py").write_text(_example())
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = [l.split() for l in r.stdout.splitlines()[1:] if l.strip()]
    assert len(rows) == 2 and all(row[1] == "pass" for row in rows), r.stdout
    assert {"hyper.exr", "hyper.png", "hyper.omnidir.json"} <= {p.name for p in tmp_path.iterdir()}
