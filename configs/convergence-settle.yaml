# Convergence in the time step: one particle settling into a padded plane, three time treatments
# (symplectic Euler, the paper's scheme; the same with implicit viscous stresses; velocity Verlet)
# at steps 1 ms / 2^k, k = 2..10. About 10 s on one CPU core (once the kernels are compiled).
#   warpdfc run configs/convergence-settle.yaml
#   python experiments/work_precision.py results/convergence-settle
#
# The particle (aggregate r = 2 mm, mortar h = 1.5 mm) starts at rest 0.5 mm above its
# zero-stress height L0 = r + h/2 + p = 3.75 mm, inside the mortar contact (which starts at
# r + h + p = 4.5 mm); gravity and the mortar pull it down, it overshoots the equilibrium and
# rings down in the viscous mortar. 40 ms cover the first few oscillations: the particle is not
# at rest, so work_precision.py measures each case against the finest step (the largest
# position difference over the 41 snapshots) and gives the observed order from successive
# differences. configs/convergence-rest.yaml is the same particle run to rest, against the
# analytic equilibrium height.
#
# Made so that the time-discretisation error is measurable above the float32 velocity round-off
# (about 1e-8 m) at steps the stability bound allows:
# - the law is smooth along the path: Newtonian mortar (tau0 = 0; kappa0 then has no effect, so
#   1), no tensile cap (sigma_t: null); the particle's path stays in the mortar contact;
# - the aggregate core never reaches the plane (its centre stays above z = 3.2 mm > r), so E_Na
#   only enters the step bound: 1e6 Pa makes that bound (3.1e-4 s with one contact,
#   solver.coordination: 1) the bound of the dynamics this particle has. With E_Na = 1e8 the
#   bound would be ten times smaller and at those steps velocity Verlet's error is round-off.
# The particle file: np.savez("convergence-settle.npz", x=[[0, 0, 0.00425]], r=[0.002])
name: convergence-settle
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
  duration: 0.04
  coordination: 1        # one contact: the particle and the plane
output:
  interval: 0.001        # a whole number of steps for every dt below
  fields: [x, v]
sweep:
  grid:
    solver.dt: [2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 1.5625e-5, 7.8125e-6, 3.90625e-6,
                1.953125e-6, 9.765625e-7]
  cases:
    - {solver.integrator: symplectic_euler, solver.viscous: explicit}
    - {solver.integrator: symplectic_euler, solver.viscous: implicit}
    - {solver.integrator: velocity_verlet, solver.viscous: explicit}
