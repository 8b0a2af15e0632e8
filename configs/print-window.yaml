# Printing window of one mortar: nozzle speed x layer height at a fixed flux (16 mm nozzle,
# 0.1 m/s mean extrusion speed). Four CPU-sized cases of 190-270 particles, 15-30 s each.
#   warpdfc run configs/print-window.yaml
#   python -c "import xarray as xr; print(xr.open_dataset('results/print-window/sweep.nc')[['strand_width', 'stadium_width', 'strand_height', 'area_ratio']].to_dataframe())"
name: print-window
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 300             # >= rho g t / sqrt(3) = 156 Pa (Roussel) for the highest layer, 12 mm
  eta_inf: 5
scene:
  kind: print
  nozzle_diameter: 0.016
  extrusion_speed: 0.1
  layers: 1
  path_length: 0.08
  stations: 4
solver:
  duration: 0.8         # >= the longest print time, path_length / 0.1 m/s
output:
  interval: 0.04
  fields: [x]
sweep:
  grid:
    scene.nozzle_speed: [0.1, 0.15]
    scene.layer_height: [0.008, 0.012]
