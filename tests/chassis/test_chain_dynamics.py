"""The numba chain's hull multibody (chassis.chain_dynamics) against PyBullet's own dynamics of the same URDF."""
from __future__ import annotations

import os
import tempfile

import numpy as np
import pybullet as pb
import pytest

from chassis import ChassisParameters
from chassis.chain_dynamics import ChainDynamics
from chassis.urdf import hull_urdf


@pytest.fixture(scope="module")
def pybullet_hull():
    """The chain's hull URDF (hull, wheels, idler, sprocket; no shoes) in a PyBullet world."""
    p = ChassisParameters()
    cid = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -p.gravity_m_per_s2, physicsClientId=cid)
    fd, path = tempfile.mkstemp(suffix=".urdf")
    with os.fdopen(fd, "w") as f:
        f.write(hull_urdf(p, chain=True))
    body = pb.loadURDF(path, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    os.unlink(path)
    yield cid, body
    pb.disconnect(physicsClientId=cid)


def test_chain_hull_mass_matrix_and_bias_match_pybullet(pybullet_hull):
    """At 20 random states (pitch +-0.3 rad, wheels and idler anywhere in their travel, any
    sprocket angle, velocities up to 2 m/s and 3 rad/s) the numba chain's mass matrix equals
    PyBullet's calculateMassMatrix of the same URDF, and its G - C equals minus PyBullet's
    inverse dynamics at zero acceleration (gravity, centrifugal and Coriolis terms, from
    PyBullet's Featherstone recursion), both to 1e-8 of their largest entry (the URDF
    writes inertias to 9 digits): the Lagrangian written by hand in chain_dynamics is the
    multibody PyBullet builds."""
    cid, body = pybullet_hull
    rng = np.random.default_rng(7)
    dyn = ChainDynamics(ChassisParameters(), np.array([-50.0, 500.0]), np.zeros(2), np.zeros(2, dtype=np.int64), 90)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-0.3, 0.3, 1), rng.uniform(-0.15, 0.15, 6),
                            rng.uniform(-0.14, 0.14, 1), rng.uniform(-np.pi, np.pi, 1)])
        v = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 1), rng.uniform(-2, 2, 6),
                            rng.uniform(-2, 2, 1), rng.uniform(-3, 3, 1)])
        dyn.st[[0, 1, 2]] = q[:3]
        dyn.st[3:6] = v[:3]
        dyn.st[6:12] = q[3:9]
        dyn.st[12:18] = v[3:9]
        dyn.g[:] = (q[9], q[10], v[9], v[10])
        mass, bias = dyn.mass_and_bias()
        m_pb = np.array(pb.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
        tau = np.array(pb.calculateInverseDynamics(body, q.tolist(), v.tolist(), [0.0] * 11,
                                                   physicsClientId=cid))
        assert np.allclose(mass, m_pb, rtol=1e-8, atol=1e-8 * np.abs(m_pb).max())
        assert np.allclose(bias, -tau, rtol=1e-8, atol=1e-8 * np.abs(tau).max())
