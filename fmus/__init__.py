"""The hydropneumatic circuit: plain-Python physics and its FMU builder."""
__all__: list[str] = []
