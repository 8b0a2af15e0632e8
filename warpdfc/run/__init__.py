"""The host run: `simulation.Simulation` (model, time step, stop and the scheduled host work of
one or more cases), `world.World` (the host API a scene sees of its case) and `deferred` (host
work run while the device steps)."""
