"""``import raycga`` makes the plugins loadable by name, whether Mitsuba is
imported after it (the import hook) or before it, without importing Mitsuba itself."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

LOAD = ("mi.set_variant('scalar_rgb'); "
        "print(mi.load_dict({'type': 'paraboloid'}).class_name(), "
        "mi.load_dict({'type': 'catadioptric'}).class_name())")


@pytest.mark.mitsuba
@pytest.mark.parametrize("order", ["raycga first", "mitsuba first"])
def test_plugins_load_by_name(order):
    imports = ("import raycga, sys; assert 'mitsuba' not in sys.modules; import mitsuba as mi"
               if order == "raycga first" else "import mitsuba as mi; import raycga")
    r = subprocess.run([sys.executable, "-c", f"{imports}; {LOAD}"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["Paraboloid", "CatadioptricCamera"]
