"""The mirror from two of eccentricity, semi-latus rectum, distance between the
foci and rim radius (the rig builders' inputs), solved and checked back."""
import math

import pytest

from raycga.geometry import ConicMirror, second_focus, solve_mirror


def test_rig_geometry_solves():
    """Each solution reproduces the two quantities it was solved from."""
    a, ell, tmin = solve_mirror("hyperboloid", rim_radius=2.0, focal_distance=3.0,
                                     theta_min=70.0)
    assert ConicMirror(a, ell, 90.0 if a > 1 else 0.0).focal_distance() == pytest.approx(3.0, rel=1e-10)
    assert ConicMirror(a, ell, 70.0).rim_radius() == pytest.approx(2.0, rel=1e-10)
    a, ell, tmin = solve_mirror("hyperboloid", rim_radius=1.0, focal_distance=1.0)
    assert tmin == pytest.approx(ConicMirror.default_theta_min_deg(a))
    assert ConicMirror(a, ell, tmin).rim_radius() == pytest.approx(1.0, rel=1e-10)
    a, ell, _ = solve_mirror("spheroid", rim_radius=0.4, focal_distance=2.0, theta_min=100)
    assert 0 < a < 1 and ConicMirror(a, ell, 90.0 if a > 1 else 0.0).focal_distance() == pytest.approx(2.0, rel=1e-10)
    assert ConicMirror(a, ell, 100.0).rim_radius() == pytest.approx(0.4, rel=1e-10)
    a, ell, _ = solve_mirror("spheroid", semi_latus_rectum=0.75, focal_distance=1.0)
    assert a == pytest.approx(0.5, rel=1e-12)
    a, ell, _ = solve_mirror("hyperboloid", eccentricity=1.5, focal_distance=1.0)
    assert ell == pytest.approx(5 / 12, rel=1e-14)
    a, ell, _ = solve_mirror("hyperboloid", semi_latus_rectum=5 / 12, focal_distance=1.0)
    assert a == pytest.approx(1.5, rel=1e-10)
    assert solve_mirror("hyperboloid")[:2] == (2.0, 1.0)
    assert second_focus(2.0, 1.5) == pytest.approx(-2.0)
    assert second_focus(0.5, 0.75) == pytest.approx(1.0)
    assert second_focus(1.0, 1.0) == math.inf


