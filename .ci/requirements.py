"""Print the requirements declared in pyproject.toml, one per line, for pip -r.

    python .ci/requirements.py build test > requirements.txt

``build``: [build-system].requires; ``run``: [project].dependencies (always
included); any other word: that optional-dependencies extra.  One list, kept in
pyproject.toml: the Makefile installs exactly what the project declares.
"""
import sys
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

meta = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
reqs = list(meta["project"]["dependencies"])
for group in sys.argv[1:]:
    if group == "build":
        reqs += meta["build-system"]["requires"]
    elif group != "run":
        reqs += meta["project"]["optional-dependencies"][group]
print("\n".join(dict.fromkeys(reqs)))
