"""Fixtures shared by the cosim tests: one LocalCluster for every test that runs cases on dask (it costs seconds)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def dask_client():
    """A real 2-process LocalCluster (one thread each), shared by the sweep and sensitivity tests."""
    from cosim.sweep import local_client

    client = local_client(2)
    yield client
    cluster = client.cluster
    client.close()
    cluster.close()
