"""A run's arm as a serial chain of the generic core (``model.chain``): the true one, the one the controllers know
(X_hat, or a URDF arm's estimates) and the one of the model-based controllers' inertial estimate.

Apart from ``sim.serial_run`` so that ``sim.compile`` (computed bounds, ``sim.bounds_estimate``) reads the chain
without importing the closed loop.
"""

from __future__ import annotations

import numpy as np

from ..config.schemas import PhysicalDynamics, PlanarArm, RunConfig, UrdfArm
from ..model.chain import Chain, friction_coefficients, planar_chain


def hat_chain(chain: Chain, X_hat) -> Chain:
    """The planar chain with the estimated link lengths X_hat (only its kinematics are read, Section 3)."""
    X_hat = np.asarray(X_hat, dtype=float)
    if X_hat.shape != (chain.n,):
        raise ValueError(f"X_hat needs {chain.n} entries, one per link (n = {chain.n}), got {X_hat.shape[0]}")
    return planar_chain(X_hat, chain.mass, chain.com[:, 0], chain.inertia, chain.gravity)


def true_chain(cfg: RunConfig) -> tuple[Chain, np.ndarray]:
    """The true arm of a run as a Chain, and its friction constants (5, n) of Eq. (2.3) per joint.

    A planar arm from its links (a link without ``friction`` has ``uncertainty.friction``); the paper's arm from
    its physical parameters (``dynamics: {kind: physical}``), with ``uncertainty.friction`` at every joint.
    """
    robot, fr = cfg.robot, cfg.uncertainty.friction
    if isinstance(robot, UrdfArm):  # its chain from Pinocchio (sim.urdf_chain), friction per joint as a planar arm's
        from .urdf_chain import urdf_chain

        d = [[f.d0, f.d1, f.d2, f.d3, f.d4] for f in (robot.friction[i] or fr if robot.friction else fr
                                                       for i in range(robot.n))]
        return urdf_chain(robot), np.ascontiguousarray(np.array(d, float).T)
    if isinstance(robot, PlanarArm):
        links = robot.links
        chain = planar_chain(robot.X, [ln.mass for ln in links], [ln.com for ln in links],
                             [ln.inertia for ln in links], robot.gravity)
        d = np.array([[f.d0, f.d1, f.d2, f.d3, f.d4] for f in (ln.friction or fr for ln in links)], float).T
        return chain, np.ascontiguousarray(d)
    dyn = robot.dynamics
    if not isinstance(dyn, PhysicalDynamics):
        raise ValueError("robot.dynamics: the generic core needs the physical link parameters ({kind: physical, "
                         "masses, com, inertias}), or a planar arm (robot: {kind: planar, links: [...]})")
    return planar_chain(robot.X, dyn.masses, dyn.com, dyn.inertias, dyn.gravity), friction_coefficients(
        [fr.d0, fr.d1, fr.d2, fr.d3, fr.d4], 3)


def controller_chain(cfg: RunConfig, chain: Chain, exact_kinematics: bool = False) -> Chain:
    """The chain the controllers know: a URDF arm's with ``uncertainty.placement_offsets`` and ``inertial_error``
    (``sim.urdf_chain.estimated_chain``), a planar one's with the estimated lengths X_hat (``hat_chain``); with
    ``exact_kinematics`` (Zergeroglu's ``kinematics: exact``) the true kinematics."""
    unc = cfg.uncertainty
    if isinstance(cfg.robot, UrdfArm):
        from .urdf_chain import estimated_chain

        return estimated_chain(chain, None if exact_kinematics else unc.placement_offsets, unc.inertial_error)
    return hat_chain(chain, cfg.robot.X if exact_kinematics else unc.X_hat)


def model_chain(cfg: RunConfig, chain: Chain, exact_kinematics: bool = False) -> Chain:
    """The chain of the model-based controllers' M_hat, C_hat, G_hat (``SerialRun.chain_m``): a URDF arm's estimated
    chain (``controller_chain``); for a planar arm the true ``chain``, or with ``uncertainty.inertial_error`` the links
    with the estimated masses, centres of mass and inertias (the true lengths and gravity)."""
    if isinstance(cfg.robot, UrdfArm):
        return controller_chain(cfg, chain, exact_kinematics)
    err = cfg.uncertainty.inertial_error
    if err is None:
        return chain
    robot = cfg.robot
    assert isinstance(robot, PlanarArm)  # the schema gives the paper's arm Y_hat instead

    def estimated(values, rel):
        return np.asarray(values, float) * (1.0 + (np.zeros(chain.n) if rel is None else np.asarray(rel, float)))

    links = robot.links
    return planar_chain(robot.X, estimated([ln.mass for ln in links], err.mass),
                        estimated([ln.com for ln in links], err.com), estimated([ln.inertia for ln in links],
                                                                                 err.inertia), robot.gravity)
