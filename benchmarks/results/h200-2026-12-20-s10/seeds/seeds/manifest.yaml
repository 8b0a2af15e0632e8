name: convergence-print-size-seeds-gpu
created: '2026-12-20T04:55:00+00:00'
start_time: '2026-12-20T04:55:00+00:00'
end_time: '2026-12-20T04:57:13+00:00'
device: cuda:0
git_commit: 2e5561ac0cad8b57c06cabf21b183d89928c90d3
versions:
  warpdfc: unknown
  warp: 1.20.1
  numpy: 2.5.2
  xarray: 2026.9.0
  netCDF4: 1.7.5.1.post1
  python: 3.12.3
executor: batch
workers: 1
config:
  name: convergence-print-size-seeds-gpu
  device: cuda
  seed: 1
  material:
    density: 2300.0
    aggregate_radius: 0.0015
    mortar_thickness: 0.001
    E_Nm: 500000.0
    E_Na: 100000000.0
    alpha_a: 0.25
    beta: 0.5
    kappa0: 100.0
    sigma_t: 2500.0
    tau0: 300.0
    eta_inf: 5.0
    n: 1.0
    mu_a: null
    A_thix: 0.0
    rest_rate: null
    rest_strain: 0.0
    static_friction: null
    rolling: null
    thixotropy: null
  scene:
    kind: print
    nozzle_diameter: 0.016
    nozzle_speed: 0.1
    extrusion_speed: 0.1
    layer_height: 0.008
    layers: 1
    path_length: 0.08
    stations: 4
    substrate_padding: null
    nozzle_padding: null
    deposition: nozzle
    cycle_time: null
  solver:
    dt: auto
    duration: 0.8
    gravity: [0.0, 0.0, -9.81]
    integrator: symplectic_euler
    viscous: implicit
    safety: 0.5
    check_dt: true
    history_slots: auto
    coordination: 12
  output:
    interval: 0.04
    fields: [x]
  error:
    estimates: []
    dt_ratio: auto
    dt_order: nominal
    stable_fraction: 0.9
    size_ratio: 1.25
    size_order: 1.0
  sweep:
    grid:
      seed: [1, 2, 3]
    zip:
      material.aggregate_radius: [0.002, 0.0014142, 0.001, 0.00070711, 0.0005, 0.00035355]
      material.mortar_thickness: [0.0013333, 0.0009428, 0.0006667, 0.0004714, 0.0003333, 0.0002357]
cases:
- id: 3c57163150
  params:
    seed: 1
    material.aggregate_radius: 0.002
    material.mortar_thickness: 0.0013333
  status: ok
- id: 9b80691eed
  params:
    seed: 1
    material.aggregate_radius: 0.0014142
    material.mortar_thickness: 0.0009428
  status: ok
- id: 34746f7dfd
  params:
    seed: 1
    material.aggregate_radius: 0.001
    material.mortar_thickness: 0.0006667
  status: ok
- id: 60d357b632
  params:
    seed: 1
    material.aggregate_radius: 0.00070711
    material.mortar_thickness: 0.0004714
  status: ok
- id: d6ff2ef01b
  params:
    seed: 1
    material.aggregate_radius: 0.0005
    material.mortar_thickness: 0.0003333
  status: ok
- id: afea04c2eb
  params:
    seed: 1
    material.aggregate_radius: 0.00035355
    material.mortar_thickness: 0.0002357
  status: ok
- id: d6e34763cd
  params:
    seed: 2
    material.aggregate_radius: 0.002
    material.mortar_thickness: 0.0013333
  status: ok
- id: a2209bba26
  params:
    seed: 2
    material.aggregate_radius: 0.0014142
    material.mortar_thickness: 0.0009428
  status: ok
- id: fee2f78df6
  params:
    seed: 2
    material.aggregate_radius: 0.001
    material.mortar_thickness: 0.0006667
  status: ok
- id: 07aa682069
  params:
    seed: 2
    material.aggregate_radius: 0.00070711
    material.mortar_thickness: 0.0004714
  status: ok
- id: 950955cb9a
  params:
    seed: 2
    material.aggregate_radius: 0.0005
    material.mortar_thickness: 0.0003333
  status: ok
- id: 8c06ec9b73
  params:
    seed: 2
    material.aggregate_radius: 0.00035355
    material.mortar_thickness: 0.0002357
  status: ok
- id: 01b10cc567
  params:
    seed: 3
    material.aggregate_radius: 0.002
    material.mortar_thickness: 0.0013333
  status: ok
- id: d159d6dc0e
  params:
    seed: 3
    material.aggregate_radius: 0.0014142
    material.mortar_thickness: 0.0009428
  status: ok
- id: 5961264b37
  params:
    seed: 3
    material.aggregate_radius: 0.001
    material.mortar_thickness: 0.0006667
  status: ok
- id: e7be45d50c
  params:
    seed: 3
    material.aggregate_radius: 0.00070711
    material.mortar_thickness: 0.0004714
  status: ok
- id: 9c229bd27d
  params:
    seed: 3
    material.aggregate_radius: 0.0005
    material.mortar_thickness: 0.0003333
  status: ok
- id: 0fa90a55f7
  params:
    seed: 3
    material.aggregate_radius: 0.00035355
    material.mortar_thickness: 0.0002357
  status: ok
