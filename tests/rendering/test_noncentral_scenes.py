"""The non-central demo scenes: read back as TracedRigs, rendered by Mitsuba,
validated against the curves of their lines' projected points."""
from pathlib import Path

import pytest

from raycga.cameras import TracedRig
from raycga.rendering import render as R
from raycga.rendering import scene as S
from raycga.validation.run import validate_scene

SCENES = Path(__file__).resolve().parents[2] / "scenes"


@pytest.mark.parametrize("name", ["displaced_lines_exact.xml", "sphere_lines_exact.xml"])
def test_noncentral_scene_validates(name, tmp_path):
    R.set_variant("llvm_ad_rgb")
    rig = S.rig(R.load_scene(SCENES / name, (64, 64)))
    assert isinstance(rig, TracedRig) and rig.resolution == (64, 64)
    run = validate_scene(SCENES / name, spp=32, resolution=(384, 384), variant="llvm_ad_rgb",
                         progress=False, save=tmp_path / "out.exr")
    table = run.table()
    assert all(r.model == "traced" for r in run.results), table
    assert not any(r.status == "fail" for r in run.results), table
    assert sum(r.status == "pass" for r in run.results) >= 6, table
    # EXR and PNG written; no unified camera file for a rig without one
    assert (tmp_path / "out.exr").is_file() and (tmp_path / "out.png").is_file()
    assert not (tmp_path / "out.omnidir.json").exists()


def test_central_scene_still_gives_its_unified_camera():
    R.set_variant("llvm_ad_rgb")
    cam = S.rig(R.load_scene(SCENES / "hyper_lines_exact.xml", (64, 64)))
    assert cam.__class__.__name__ == "UnifiedCamera"
