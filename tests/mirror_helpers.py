"""Independent helpers of the conic mirror tests (tests/geometry): angles and
directions written out here, not taken from the code under test."""
import math

import numpy as np


def limit_deg(alpha):
    """Polar angles (degrees) at or below which the focus's sheet has no
    point: the half-angle of the asymptotic cone, where 1 = alpha cos theta."""
    return math.degrees(math.acos(1.0 / alpha)) if alpha >= 1.0 else 0.0


def sph(theta, phi):
    """Unit vectors of polar angle theta (from +z) and azimuth phi (radians)."""
    theta, phi = np.broadcast_arrays(np.asarray(theta, float), np.asarray(phi, float))
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def theta_deg_of(v):
    """Polar angle (degrees) of vectors v, from atan2 (accurate everywhere)."""
    v = np.asarray(v, float)
    return np.degrees(np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2]))
