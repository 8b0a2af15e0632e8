# The cell-size check of configs/rheometer-pressure-cell-size.yaml with polydisperse aggregates
# (radius uniform in 1.5-2.5 mm, mean 2 mm): does the small cell's dependence on its size come
# from the monodisperse lattice ordering into sliding layers? Start: FCC at the zero-stress
# spacing of the largest sphere, five (500 particles), seven (1372) and ten (4000: the five doubled
# along each axis) cells a side, two seeds for five and seven; 10 1/s at
# 110 Pa to a strain of 4, averaged from strain 1.5. docs/rheometer.md.
#   warpdfc run configs/rheometer-pressure-polydisperse.yaml --workers 1
name: rheometer-pressure-polydisperse
seed: 1
material:
  density: 2300
  aggregate_radius: {distribution: uniform, min: 0.0015, max: 0.0025}
  mortar_thickness: 0.001
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: rheometer
  rate: 10.0
  cell: [0.04243, 0.04243, 0.04243]   # five FCC cells of sqrt(2) (2 r_max + h)
  normal_stress: 110.0
  steady_strain: 1.5
solver:
  duration: 0.4
  safety: 1.0
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
sweep:
  zip:                  # five, seven and ten lattice cells a side (500, 1372, 4000 particles)
    scene.cell: [[0.04243, 0.04243, 0.04243], [0.0594, 0.0594, 0.0594], [0.08485, 0.08485, 0.08485],
                 [0.04243, 0.04243, 0.04243], [0.0594, 0.0594, 0.0594]]
    seed: [1, 1, 1, 2, 2]
