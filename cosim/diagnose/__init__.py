"""Measured-data diagnosis of the single-cylinder rig: load, simulate, calibrate, extend."""
__all__: list[str] = []
