"""Floating-base RNEA against the articulated-body algorithm and the mass matrix."""

from __future__ import annotations

import numpy as np
import pytest

import freefloat as ff


@pytest.mark.parametrize("name", ["satellite_iiwa14", "seed_two_link", "dual_arm_satellite"])
def test_rnea_inverts_the_free_floating_forward_dynamics(name):
    robot = ff.robots.get(name)
    n, k = robot.n_joints, robot.twist_dim
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd, tau = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        qdd = robot.joint_accelerations(q, qd, tau)
        twist = robot.base_twist(q, qd)
        mass = robot.mass_matrix(q)
        # RNEA is affine in the accelerations with slope M: the base acceleration that cancels
        # the base wrench is then the free-floating one, and the joint forces must be tau.
        bias = robot.inverse_dynamics(q, qd, np.zeros(n), twist, np.zeros(k))
        np.testing.assert_allclose(bias, robot.bias_forces(q, qd, twist), atol=1e-12)
        base_acc = -np.linalg.solve(mass[:k, :k], mass[:k, k:] @ qdd + bias[:k])
        forces = robot.inverse_dynamics(q, qd, qdd, twist, base_acc)
        scale = 1.0 + np.abs(tau).max()
        assert np.abs(forces[:k]).max() <= 1e-11 * scale
        np.testing.assert_allclose(forces[k:], tau, atol=1e-11 * scale)
        np.testing.assert_allclose(
            forces, mass @ np.concatenate([base_acc, qdd]) + bias, atol=1e-11 * scale
        )
