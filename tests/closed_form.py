"""Closed-form kinematics of the default robot, derived by hand from the URDF.

An independent reference for the kinematics computed from the MultibodyPlant.
"""

import numpy as np

# Geometry of drake_mm/models/urdf/mobile_manipulator.urdf, read off the file by hand.
A_MOUNT = 0.10          # arm base ahead of the platform's reference point
Z_SHOULDER = 0.274 + 0.06 + 0.156   # top plate + arm base + turret = 0.49 m
L2, L3 = 0.205, 0.200


def h_closed_form(q):
    x, y, psi, th1, th2, th3 = q
    r = L2 * np.cos(th2) + L3 * np.cos(th2 + th3)
    return np.array([
        x + A_MOUNT * np.cos(psi) + r * np.cos(psi + th1),
        y + A_MOUNT * np.sin(psi) + r * np.sin(psi + th1),
        Z_SHOULDER + L2 * np.sin(th2) + L3 * np.sin(th2 + th3),
    ])


def J_closed_form(q):
    """Hand-derived J (3 x 5) w.r.t. v = [u, omega, th1d, th2d, th3d]."""
    x, y, psi, th1, th2, th3 = q
    r = L2 * np.cos(th2) + L3 * np.cos(th2 + th3)
    dr2 = -L2 * np.sin(th2) - L3 * np.sin(th2 + th3)
    dr3 = -L3 * np.sin(th2 + th3)
    c, s = np.cos(psi + th1), np.sin(psi + th1)
    return np.array([
        [np.cos(psi), -A_MOUNT * np.sin(psi) - r * s, -r * s, dr2 * c, dr3 * c],
        [np.sin(psi), A_MOUNT * np.cos(psi) + r * c, r * c, dr2 * s, dr3 * s],
        [0.0, 0.0, 0.0, L2 * np.cos(th2) + L3 * np.cos(th2 + th3), L3 * np.cos(th2 + th3)],
    ])
