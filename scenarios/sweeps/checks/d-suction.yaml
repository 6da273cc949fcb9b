# Does cavitation under suction keep the narrow pipe from stiffening the suspension?
# In road mode the oil chambers are joined to the tank at atmospheric pressure. On
# compression the annulus chamber draws oil in through its pipe; a 1.5 mm pipe cannot
# pass it, the chamber falls to the cavitation pressure (5 kPa) and the oil can resist
# compression with at most (p_tank - p_cav) A2, about 83 N, whatever d. The paper's
# model lets the pressure fall below zero absolute (domain-notes section 2), so there
# the narrow pipe resists both strokes. Here the tank (and with it the line) is held at
# 1.1 and 3.1 MPa absolute, which lets the pipe pull up to about 0.95 and 2.7 kN before
# the chamber cavitates; the gas pre-charge is raised so that the static force at the
# static stroke (19.5 mm) is unchanged (p0 + (p_tank - p_atm) (A2/A1) (V0/Vs)^-n). The
# gas spring is then stiffer (x1.27 and x1.82 at the static stroke): the 6 and 12 mm
# rows, whose pipes hardly load the oil, show what that alone does. l = 0.5 m,
# L = 85 mm, both barriers. Not the paper's machine: a diagnosis.
# Run: cosim sweep scenarios/sweeps/checks/d-suction.yaml --out runs/sweeps/checks/d-suction
description: d = 1.5, 3, 4.5, 6, 12 mm with the tank at 0.1 (paper), 1.1 and 3.1 MPa absolute (suction headroom before cavitation)
scenarios:
  trapezoid: ../../trapezoid.yaml
  step: ../../step.yaml
set:
  units.hydraulics.parameters.pipe_length: 0.5
  units.hydraulics.parameters.gas_chamber_length: 0.085
cases:
  - {units.hydraulics.parameters.tank_pressure: 101325, units.hydraulics.parameters.gas_precharge_pressure: 801325, units.hydraulics.parameters.pipe_diameter: 0.0015}
  - {units.hydraulics.parameters.tank_pressure: 101325, units.hydraulics.parameters.gas_precharge_pressure: 801325, units.hydraulics.parameters.pipe_diameter: 0.003}
  - {units.hydraulics.parameters.tank_pressure: 101325, units.hydraulics.parameters.gas_precharge_pressure: 801325, units.hydraulics.parameters.pipe_diameter: 0.0045}
  - {units.hydraulics.parameters.tank_pressure: 101325, units.hydraulics.parameters.gas_precharge_pressure: 801325, units.hydraulics.parameters.pipe_diameter: 0.006}
  - {units.hydraulics.parameters.tank_pressure: 101325, units.hydraulics.parameters.gas_precharge_pressure: 801325, units.hydraulics.parameters.pipe_diameter: 0.012}
  - {units.hydraulics.parameters.tank_pressure: 1100000, units.hydraulics.parameters.gas_precharge_pressure: 1018787, units.hydraulics.parameters.pipe_diameter: 0.0015}
  - {units.hydraulics.parameters.tank_pressure: 1100000, units.hydraulics.parameters.gas_precharge_pressure: 1018787, units.hydraulics.parameters.pipe_diameter: 0.003}
  - {units.hydraulics.parameters.tank_pressure: 1100000, units.hydraulics.parameters.gas_precharge_pressure: 1018787, units.hydraulics.parameters.pipe_diameter: 0.0045}
  - {units.hydraulics.parameters.tank_pressure: 1100000, units.hydraulics.parameters.gas_precharge_pressure: 1018787, units.hydraulics.parameters.pipe_diameter: 0.006}
  - {units.hydraulics.parameters.tank_pressure: 1100000, units.hydraulics.parameters.gas_precharge_pressure: 1018787, units.hydraulics.parameters.pipe_diameter: 0.012}
  - {units.hydraulics.parameters.tank_pressure: 3100000, units.hydraulics.parameters.gas_precharge_pressure: 1454288, units.hydraulics.parameters.pipe_diameter: 0.0015}
  - {units.hydraulics.parameters.tank_pressure: 3100000, units.hydraulics.parameters.gas_precharge_pressure: 1454288, units.hydraulics.parameters.pipe_diameter: 0.003}
  - {units.hydraulics.parameters.tank_pressure: 3100000, units.hydraulics.parameters.gas_precharge_pressure: 1454288, units.hydraulics.parameters.pipe_diameter: 0.0045}
  - {units.hydraulics.parameters.tank_pressure: 3100000, units.hydraulics.parameters.gas_precharge_pressure: 1454288, units.hydraulics.parameters.pipe_diameter: 0.006}
  - {units.hydraulics.parameters.tank_pressure: 3100000, units.hydraulics.parameters.gas_precharge_pressure: 1454288, units.hydraulics.parameters.pipe_diameter: 0.012}
