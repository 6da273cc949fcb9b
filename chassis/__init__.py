"""In-plane tracked chassis in PyBullet (the multibody side)."""
__all__: list[str] = []
