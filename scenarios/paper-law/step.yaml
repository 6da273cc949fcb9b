# Paper configuration fitted by `cosim sensitivity scenarios/sensitivity/unstated.yaml` (stage paper-law):
# the unstated choices inside their ranges that best meet the fit set ['d15_trapezoid', 'd15_step', 'peak_acc_40', 'breakdown_40', 'breakdown_110', 'd6_d12_trapezoid', 'd6_d12_step']
# (../../docs/paper-fit-set.yaml). Nominal scenarios stay in scenarios/; see paper-law/fit.md of the study.
# Fitted values: pretension=2218.98, tensioner_spring=0.00199596, wheel_spacing=0.586809, idler_x=1.70919, idler_z=-0.259415, sprocket_x=-1.70048, sprocket_z=-0.239199, pitch_inertia=2099.95, shoe_mass=3.09948, contact_stiffness=501221, contact_damping=2167, stop_stiffness=8.5024e+07, stop_damping=59810.4, loss_out=1.99414, loss_in=0.303838, bulk_modulus=5.06563e+08, window_start=1.98653, window_end=14.0084, cavitation=0.75
name: paper-step
description: Step barrier, 200 mm, 1 km/h, road mode (paper 5.2)
units:
  hydraulics:
    path: builtin
    parameters:
      pipe_diameter: 0.006
      pipe_length: 0.5
      gas_chamber_length: 0.085
      tension_initial_pressure: 2361558.2811928806
      accumulator_b_gas_volume: 0.0019959586807509967
      end_stop_stiffness: 85024002.51932412
      end_stop_damping: 59810.4015221822
      pipe_loss_outflow: 1.9941362606026667
      pipe_loss_inflow: 0.3038382814772045
      oil_bulk_modulus: 506562935.9297218
      cavitation_pressure: -1000000000.0
  chassis:
    type: pybullet
    track: band
    parameters:
      static_compression_m: 0.0195
      physics_step_s: 0.0005
      track_pretension_n: 2218.978834873346
      wheel_x_m:
      - 1.4670212856491598
      - 0.8802127713894959
      - 0.293404257129832
      - -0.293404257129832
      - -0.8802127713894959
      - -1.4670212856491598
      idler_x_m: 1.7091900521261003
      idler_z_m: -0.25941459629882463
      sprocket_x_m: -1.7004827040272705
      sprocket_z_m: -0.23919869307008734
      hull_pitch_inertia_kgm2: 2099.9478553514396
      shoe_mass_kg: 3.0994786791164985
      band_contact_stiffness_n_per_m: 501220.83330801077
      band_contact_damping_ns_per_m: 2166.9953512461707
master:
  algorithm: gauss-seidel
  macro_step_s: 0.0005
  extrapolation: constant
  feedthrough: []
  end_time_s: 20.0
road:
  type: step
  start_x_m: 2.5
  height_m: 0.2
events:
- time_s: 0.0
  mode: road
outputs:
  ride_window_s:
  - 1.986526083871015
  - 14.00840589926095
  ride_sample_s: 0.005
