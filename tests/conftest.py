"""Shared fixtures: the paper's Section 4 constants."""

import numpy as np
import pytest

X_N = np.array([0.4, 0.36, 0.3])
Y_N = np.array([7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0])
Q0 = np.array([-np.pi / 2, np.pi / 2, 0.0])
CK = np.full(3, 0.05)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
