"""The Panda's Python peer of ``bench_sim.py`` (benchmarks/_panda_law.py) is the compiled TSM law: from the same state
(q, qd, t, integral) its torque v of (3.10), (3.23), (3.13), its kinematics from Pinocchio, is the generic core's
step to 1e-9 relative, inside and outside the boundary layer; and its reading of Pinocchio's kinematic Hessian is
d J_ik / d q_l of the frame Jacobian, by central differences."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="robot: {kind: urdf} needs the extra [robots]: pip install "
                          "'tsm-pipeline[robots]' (Pinocchio)")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import _panda  # noqa: E402
import _panda_law  # noqa: E402

if _panda.available():
    pytest.skip(_panda.available(), allow_module_level=True)


@pytest.fixture(scope="module")
def peer():
    return _panda_law.PandaLaw()


def test_the_hessian_read_from_pinocchio_is_the_jacobians_derivative(peer):
    model, data, frame = peer.model, peer.model.createData(), peer.frame
    q = peer.run.q_init + np.random.default_rng(22).uniform(-0.3, 0.3, peer.n)

    def jacobian(x):
        pin.computeJointJacobians(model, data, x)
        return pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)

    h = 1e-6
    fd = np.stack([(jacobian(q + h * dq) - jacobian(q - h * dq)) / (2 * h) for dq in np.eye(peer.n)], axis=2)
    jacobian(q)
    pin.computeJointKinematicHessians(model, data, q)
    assert np.abs(_panda_law.hessian(model, data, frame) - fd).max() < 1e-8  # measured 1.3e-10


@pytest.mark.slow
def test_the_python_step_is_the_compiled_law(peer):
    """Slow: it compiles the step (``control_step_into``), 2 min from a cold numba cache (4 s warm)."""
    assert _panda_law.oracle(peer) < 1e-9  # measured 1.3e-14
