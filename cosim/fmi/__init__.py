"""FMI support: model-description checks, units, vendor mappings, inspection, SSP export.

Modules: ``description`` (the one place an FMU file and its model description are
checked), ``units`` (physical units of FMU variables), ``mapping`` (a vendor FMU's
variables onto our port names), ``vendor`` (a scenario's FMU checked as the master will
use it), ``inspect`` (`cosim fmu inspect`), ``ssp`` (`cosim export-ssp`). The FMU as a
unit (fmpy calls) is cosim.units.fmu.
"""
__all__: list[str] = []
