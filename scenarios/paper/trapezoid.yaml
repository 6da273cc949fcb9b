# Paper configuration fitted by `cosim sensitivity scenarios/sensitivity/unstated.yaml` (stage paper):
# the unstated choices inside their ranges that best meet the fit set ['d15_trapezoid', 'd15_step', 'peak_acc_40', 'breakdown_40', 'breakdown_110', 'd6_d12_trapezoid', 'd6_d12_step']
# (../../docs/paper-fit-set.yaml). Nominal scenarios stay in scenarios/; see paper/fit.md of the study.
# Fitted values: pretension=2314.55, tensioner_spring=0.0019901, wheel_spacing=0.512598, idler_x=1.62027, idler_z=-0.259938, sprocket_x=-1.62083, sprocket_z=-0.239902, pitch_inertia=2099.4, shoe_mass=1.07038, contact_stiffness=501520, contact_damping=2020.97, stop_stiffness=5.3568e+06, stop_damping=5000.51, loss_out=1.99999, loss_in=0.880947, bulk_modulus=5.01545e+08, window_start=1.98579, window_end=14.009, cavitation=0.25
name: paper-trapezoid
description: Trapezoidal barrier, 176 mm, 1 km/h, road mode (paper 5.2)
units:
  hydraulics:
    type: fmu
    path: builtin
    parameters:
      pipe_diameter: 0.006
      pipe_length: 0.5
      gas_chamber_length: 0.085
      tension_initial_pressure: 2458909.8473297604
      accumulator_b_gas_volume: 0.0019900995470613827
      end_stop_stiffness: 5356802.672177407
      end_stop_damping: 5000.5145704385295
      pipe_loss_outflow: 1.999989568471368
      pipe_loss_inflow: 0.8809473655388103
      oil_bulk_modulus: 501544865.5846904
      cavitation_pressure: 5000.0
  chassis:
    type: pybullet
    track: band
    parameters:
      static_compression_m: 0.0195
      physics_step_s: 0.00025
      track_pretension_n: 2314.553511433059
      wheel_x_m:
      - 1.281495022332647
      - 0.768897013399588
      - 0.25629900446652937
      - -0.25629900446652937
      - -0.768897013399588
      - -1.281495022332647
      idler_x_m: 1.6202718919880505
      idler_z_m: -0.2599379585226336
      sprocket_x_m: -1.6208319511858773
      sprocket_z_m: -0.2399020667498006
      hull_pitch_inertia_kgm2: 2099.401611126403
      shoe_mass_kg: 1.0703808696032138
      band_contact_stiffness_n_per_m: 501519.8794467902
      band_contact_damping_ns_per_m: 2020.9732755837488
connections:
- default
master:
  algorithm:
    type: adaptive
    coupling: gauss-seidel
    max_step_s: 0.001
    abs_tolerance: 5.0
  macro_step_s: 0.00025
  extrapolation: constant
  energy_correction: false
  end_time_s: 20.0
road:
  type: trapezoid
  start_x_m: 2.5
  height_m: 0.176
speed_kmh: 1.0
events:
- time_s: 0.0
  mode: road
outputs:
  decimation: 1
  ride_window_s:
  - 1.9857891406570256
  - 14.009046570641114
  ride_sample_s: 0.005
