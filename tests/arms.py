"""Arms the tests build on the generic core (shared by the test files that need them)."""

from __future__ import annotations

import numpy as np

from tsm_pipeline.model.chain import serial_chain


def arm7(scale: float = 1.0):
    """A 7R arm of the anthropomorphic kind: axes z, y, z (a spherical shoulder: the three axes meet in a point),
    y (the elbow), z, y, z (the wrist); links of 0.4 m (times ``scale``), 18 kg in all, gravity along -z."""
    I, Z, Y = np.eye(3), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)
    offsets = [(0, 0, 0.34), (0, 0, 0), (0, 0, 0.4 * scale), (0, 0, 0), (0, 0, 0.4 * scale), (0, 0, 0), (0, 0, 0)]
    masses = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3]
    coms = [(0, 0, 0.1), (0, 0, 0.2), (0, 0, 0.1), (0, 0, 0.2), (0, 0, 0.1), (0, 0, 0.05), (0, 0, 0.05)]
    box = np.diag([0.1, 0.1, 0.02]) / 12 * 3.0  # a 0.1 x 0.1 x 0.3 m box, per kg
    bodies = [(m, np.array(c), m * box) for m, c in zip(masses, coms, strict=True)]
    return serial_chain([(I, o) for o in offsets], [Z, Y, Z, Y, Z, Y, Z], bodies, (0.0, 0.0, -9.81),
                        (I, (0.0, 0.0, 0.126 * scale)))
