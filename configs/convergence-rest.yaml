# The particle of configs/convergence-settle.yaml run to rest (0.5 s), against the analytic
# equilibrium height: the plane's elastic push A(L) (-s_N(L)) balances the weight m g. About 10 s
# on one CPU core.
#   warpdfc run configs/convergence-rest.yaml
#   python experiments/work_precision.py results/convergence-rest
#
# A steady state (no motion, F + m g = 0) is a fixed point of every treatment here, at any
# stable step: the resting height carries no time-discretisation error, and what remains is the
# float32 evaluation of the law (about one float32 spacing of the gap, 2e-10 m) once the
# transient has died out (its amplitude falls below that after about 0.3 s). So the error is
# flat in dt: the diagram shows what a static answer costs (the coarsest stable step), not an
# order. Steps from 3.1e-5 s down: at larger ones a particle on its first plunge (0.5 m/s)
# crosses half the neighbour skin within one 10-step chunk and the run-time guard stops it.
name: convergence-rest
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.0015
  E_Nm: 5.0e4
  E_Na: 1.0e6
  sigma_t: null
  tau0: 0
  kappa0: 1
  eta_inf: 20
  n: 1.0
scene:
  kind: particles
  file: convergence-settle.npz
  walls:
    - {type: plane, point: [0, 0, 0], normal: [0, 0, 1], padding: 0.001}
solver:
  duration: 0.5
  coordination: 1
output:
  interval: 0.05
  fields: [x, v]
sweep:
  grid:
    solver.dt: [3.125e-5, 1.5625e-5, 7.8125e-6, 3.90625e-6, 1.953125e-6]
  cases:
    - {solver.integrator: symplectic_euler, solver.viscous: explicit}
    - {solver.integrator: symplectic_euler, solver.viscous: implicit}
    - {solver.integrator: velocity_verlet, solver.viscous: explicit}
