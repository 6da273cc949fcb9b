"""Shared fixtures of the sensitivity tests: one LocalCluster for all of them."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def sens_client():
    """A real 2-process LocalCluster (one thread each), shared by the sensitivity tests."""
    from cosim.sweep import local_client

    client = local_client(2)
    yield client
    cluster = client.cluster
    client.close()
    cluster.close()
