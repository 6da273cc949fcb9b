"""FMI 3.0 slave of the hydropneumatic circuit (bundled by fmus.build_fmi3; a package so installs carry it)."""

__all__: list[str] = []
