"""Eqs. (18)-(30) as printed in the paper, typed in once for the tests."""

import math

import numpy as np


def printed(q):
    """Eqs. (18)-(30) with the paper's numbers (m25 corrected: printed -0.2 sin q3)."""
    _, q2, q3 = q
    s2, s23, c3, s3 = math.sin(q2), math.sin(q2 + q3), math.cos(q3), math.sin(q3)
    R = np.array([[0.6 + 1.35 * s2**2 + 0.1 * s23**2 + 0.4 * s2 * s23, 0, 0],
                  [0, 1.7 + 0.4 * c3, 0.2 + 0.2 * c3],
                  [0, 0.2 + 0.2 * c3, 0.2]])
    m12 = 1.35 * math.sin(2 * q2) + 0.1 * math.sin(2 * (q2 + q3)) + 0.4 * math.sin(2 * q2 + q3)
    m13 = 0.1 * math.sin(2 * (q2 + q3)) + 0.4 * math.sin(q2) * math.cos(q2 + q3)
    M = np.zeros((3, 6))
    M[0, 1], M[0, 2] = m12, m13
    M[1, 0], M[2, 0] = -m12 / 2, -m13 / 2
    M[1, 4] = -0.4 * s3
    M[1, 5] = -0.2 * s3
    M[2, 3] = 0.2 * s3
    g = np.array([0.0, -39.2 * s2 - 4.9 * s23, -4.9 * s23])
    return R, M, g
