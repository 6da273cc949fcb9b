"""Shared fixtures of the sweep tests: one LocalCluster for all of them (it costs seconds)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def dask_client():
    """A real 2-process LocalCluster (one thread each), shared by every sweep test."""
    from cosim.sweep import local_client

    client = local_client(2)
    yield client
    cluster = client.cluster
    client.close()
    cluster.close()
