"""Fixtures for the chassis tests."""
from __future__ import annotations

import pytest

from chassis import ChassisParameters, Road, TrackedChassis


@pytest.fixture
def make_chassis():
    """Factory for chassis that are closed after the test."""
    made: list[TrackedChassis] = []

    def make(*, track: str = "band", road: Road | None = None, **params) -> TrackedChassis:
        ch = TrackedChassis(params=ChassisParameters(**params), road=road or Road(kind="flat"), track=track)
        made.append(ch)
        return ch

    yield make
    for ch in made:
        ch.close()
