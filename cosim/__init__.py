"""Co-simulation master, scenarios, observers and CLI."""
__all__: list[str] = []
