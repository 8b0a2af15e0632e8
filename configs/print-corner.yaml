# One strand round a right-angle corner: an L of two 40 mm legs, the nozzle taking the corner at
# the path's speed (the velocity jumps there), then lifting off. The strand, nozzle and mortar of
# configs/print-strand.yaml. CPU-sized: about 270 particles, under a minute on one core.
#   warpdfc run configs/print-corner.yaml
# docs/toolpaths.md ("The print scene") has the keys; the stations lie on the first leg.
name: print-corner
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5           # stiff: the column in the nozzle hardly compresses under the extrusion pressure
  tau0: 300             # >= rho g t / sqrt(3) = 104 Pa (Roussel) for t = 8 mm
  eta_inf: 5            # low plastic viscosity: a longer stable step (viscous bound)
scene:
  kind: print
  nozzle_diameter: 0.016
  nozzle_speed: 0.1     # the entries' speed where they give none
  extrusion_speed: 0.1
  stations: 4
  path:
    - {line: [0.0, 0.0, 0.008], extrude: false}    # to the layer (skipped: time 0 is the first extrusion)
    - {line: [0.04, 0.0, 0.008]}                   # first leg, +x
    - {line: [0.04, 0.04, 0.008]}                  # the corner, then the second leg, +y
    - {line: [0.04, 0.04, 0.024], extrude: false}  # lift off by one nozzle diameter
solver:
  duration: 0.8         # >= the time from the first extrusion to the last (0.8 s)
output:
  interval: 0.04
  fields: [x]
