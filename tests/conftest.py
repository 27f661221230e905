"""Shared fixtures and the one variant policy of the test suite.

Layers: ``tests/cga``, ``geometry``, ``cameras``, ``validation`` and
``animation`` test the numpy layers (run them alone, without building the
plugins, with ``make test-fast`` = ``pytest -m "not mitsuba"``);
``tests/plugins``, ``rendering`` and ``apps`` test the compiled plugins and the
Mitsuba layer, and are marked ``mitsuba`` (as is any test that takes the
``variant`` or ``llvm`` fixture, and the doctests of modules that import
Mitsuba).

Variant policy: a test that asks for a variant gets it or fails; nothing is
skipped for a missing variant, an unusable LLVM backend or unbuilt plugins.
"""
from __future__ import annotations

from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: test folders of the Mitsuba layer and above
MITSUBA_TESTS = {"plugins", "rendering", "apps", "datasets"}
#: library modules that import Mitsuba (their doctests need it)
MITSUBA_MODULES = ("raycga/rendering/", "raycga/apps/", "raycga/validation/run.py",
                   "raycga/animation/trajectory.py", "raycga/datasets/",
                   "raycga/calibration/detect.py", "raycga/calibration/files.py",
                   "raycga/calibration/scene.py", "raycga/calibration/views.py")
VARIANT_FIXTURES = {"variant", "llvm"}


def pytest_configure(config):
    config.addinivalue_line("markers", "mitsuba: needs Mitsuba and raycga's compiled plugins "
                                       "(deselect with -m 'not mitsuba')")


def _needs_mitsuba(item) -> bool:
    path = Path(str(item.fspath)).resolve()
    try:
        rel = path.relative_to(HERE)
        if rel.parts and rel.parts[0] in MITSUBA_TESTS:
            return True
    except ValueError:
        rel = path.relative_to(ROOT).as_posix() if ROOT in path.parents else ""
        if any(rel.startswith(m) for m in MITSUBA_MODULES):
            return True
    return bool(VARIANT_FIXTURES & set(getattr(item, "fixturenames", ())))


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _needs_mitsuba(item):
            item.add_marker(pytest.mark.mitsuba)


def use_variant(name: str) -> str:
    """Set Mitsuba variant ``name`` with raycga's plugins, or fail saying why."""
    import raycga
    import drjit as dr
    import mitsuba as mi

    try:
        raycga.plugin_dir()
    except FileNotFoundError as e:
        pytest.fail(str(e))
    if name not in mi.variants():
        pytest.fail(f"{name} is not compiled into this Mitsuba")
    if name.startswith("llvm") and not dr.has_backend(dr.JitBackend.LLVM):
        pytest.fail(f"Dr.Jit's LLVM backend could not be initialised ({raycga.llvm_status()})")
    mi.set_variant(name)
    return name


@pytest.fixture(params=["scalar_rgb", "llvm_ad_rgb"])
def variant(request):
    """Each test in scalar_rgb and in llvm_ad_rgb."""
    return use_variant(request.param)


@pytest.fixture
def llvm():
    """The test in llvm_ad_rgb (the CLI's default variant)."""
    return use_variant("llvm_ad_rgb")
