"""FMI support: file checks, call tables, units, vendor mappings, inspection, SSP export.

Modules: ``description`` (the one place an FMU file and its model description are
checked: archive, FMI version, co-simulation, this platform's binary), ``calls`` (the FMI
2.0 / 3.0 status names and typed get/set functions), ``units`` (physical units of FMU
variables), ``mapping`` (a vendor FMU's variables onto our port names), ``inspect``
(`cosim fmu inspect`), ``ssp`` (`cosim export-ssp`). The FMU as a unit (fmpy's ctypes
calls) is cosim.units.fmu; the scenario's ``type: fmu`` is cosim.units.fmu_spec.
"""
__all__: list[str] = []
