"""What every study in ``validation/`` shares: the repository's folders, the
command that reproduces a report, the machine facts, the demo's run records
and the atomic write of the report (printed too).

Not a study itself; the scripts import it from their own folder.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import shlex
import sys
from importlib import metadata
from pathlib import Path

import raycga  # noqa: F401  (first: sets up Dr.Jit's LLVM backend and raycga's plugins)
from raycga.atomic import write_text

#: The repository: ``validation/`` is one of its top-level folders.
ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"

#: Distributions whose versions the reports record (when installed).
_PACKAGES = ("numpy", "scipy", "scikit-image", "mitsuba", "drjit",
             "opencv-contrib-python-headless", "opencv-contrib-python")


def rel(path) -> str:
    """``path`` relative to the repository when it lies inside it (for the
    reports' commands), else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def command(script: str, options) -> str:
    """The shell command that reproduces a report, from the repository's root:
    ``options`` a list of ``(flag, value)`` (``value`` ``None``: a bare flag)."""
    words = ["python", f"validation/{script}"]
    for flag, value in options:
        words.append(flag)
        if value is not None:
            words.append(str(value))
    return " ".join(shlex.quote(w) for w in words)


def versions() -> dict:
    """Installed versions of the packages the studies use."""
    out = {"python": platform.python_version(), "raycga": raycga.__version__}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "processor unknown"


def machine_facts(extra=()) -> list[str]:
    """Markdown bullet lines: the machine and the packages' versions."""
    v = versions()
    llvm = raycga.llvm_status()
    pk = ", ".join(f"{k} {val}" for k, val in v.items() if k not in ("python", "raycga"))
    lines = [
        f"- machine: {platform.system()} {platform.release()} {platform.machine()}, "
        f"{os.cpu_count()} CPUs ({_cpu()})",
        f"- python {v['python']}, raycga {v['raycga']} imported from "
        f"`{rel(Path(raycga.__file__).parent)}`",
        f"- packages: {pk}",
        f"- Dr.Jit's libLLVM: {llvm.path or 'none'}"
        + (f" ({llvm.source})" if llvm.path else f" ({llvm.reason})"),
        f"- written: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
    ]
    return lines + [f"- {e}" for e in extra]


def load_summary(renders: Path):
    """The demo's run records (``renders/summary.json``): a list of dicts, or
    ``None`` when there is no summary."""
    path = Path(renders) / "summary.json"
    if not path.is_file():
        return None
    with open(path) as f:
        data = json.load(f)
    if not isinstance(data, list):
        raise ValueError(f"{path}: not a list of run records")
    return data


def scene_file(recorded) -> Path:
    """The scene a run record names: its recorded path if it exists, else the
    file of the same name in this repository's ``scenes/``."""
    p = Path(recorded)
    return p if p.is_file() else SCENES / p.name


def same_scale(a, b) -> bool:
    return abs(float(a) - float(b)) <= 1e-12 * max(abs(float(a)), abs(float(b)))


def fmt(x, spec=".4f", none="–") -> str:
    """A number for a table (``none`` for a missing one)."""
    if x is None:
        return none
    try:
        if x != x:          # NaN
            return none
    except TypeError:
        return str(x)
    return format(x, spec)


def finish(text: str, out: Path) -> None:
    """Print the report and write it to ``out`` atomically."""
    sys.stdout.write(text)
    sys.stdout.flush()
    write_text(out, text)
    print(f"\nreport written to {rel(out)}", file=sys.stderr)
