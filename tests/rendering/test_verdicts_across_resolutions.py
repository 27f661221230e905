"""The forward-model verdicts on Mitsuba's own renders: a correct render of the
demo's exact scene passes at any resolution >= 256^2 and >= 16 spp (the
tolerances are the instrument's floor, the standard errors the render's
noise), while a mirror whose semi-latus rectum is 0.05 % off fails at 1024^2."""
import shutil
from pathlib import Path

import pytest

from raycga.apps.demo import EXACT_TOL
from raycga.rendering import render as R
from raycga.rendering import scene as S
from raycga.validation import Tolerances, format_table, validate_line_images
from raycga.validation.run import validate_scene

SCENES = Path(__file__).resolve().parents[2] / "scenes"


@pytest.mark.parametrize("res,spp", [(256, 16), (512, 32)])
def test_a_correct_render_passes_at_low_resolution(res, spp):
    run = validate_scene(SCENES / "lines_exact.xml", spp=spp, resolution=(res, res),
                         variant="llvm_ad_rgb", tolerances=EXACT_TOL, progress=False)
    table = run.table()
    assert not any(r.status == "fail" for r in run.results), table
    assert sum(r.status == "pass" for r in run.results) >= 4, table


def test_a_mirror_0p05_percent_off_fails_at_1024(tmp_path):
    """The camera's width held (the para rig's image is otherwise invariant
    under the mirror's scale): the mirror 0.05 % too large."""
    xml = (SCENES / "lines_exact.xml").read_text()
    ell = '<float name="semi_latus_rectum" value="1"/>'
    assert ell in xml
    width = '<float name="width" value="4.82842712474619"/>'      # 2 x the rim radius
    for name, value in (("nominal", "1"), ("wrong", "1.0005")):
        (tmp_path / f"{name}.xml").write_text(
            xml.replace(ell, f'<float name="semi_latus_rectum" value="{value}"/>{width}'))
    shutil.copy(SCENES / "lines.xml", tmp_path / "lines.xml")
    R.set_variant("llvm_ad_rgb")
    img = R.render(R.load_scene(tmp_path / "wrong.xml", (1024, 1024)), spp=16, progress=False)
    nominal = R.load_scene(tmp_path / "nominal.xml", (1024, 1024))
    lines = [(l.p0, l.p1, l.radius) for l in S.lines(nominal)]
    res = validate_line_images(img, S.camera(nominal), lines, tolerances=Tolerances(**EXACT_TOL))
    table = format_table(res)
    judged = [r for r in res if r.status != "skipped"]
    assert len(judged) >= 6 and all(r.status == "fail" for r in judged), table
