"""Sub-commands of the `cosim` CLI, one module each."""
__all__: list[str] = []
