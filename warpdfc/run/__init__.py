"""The host run: `simulation.Simulation` (model, time step, stop and the scheduled activities of
one or more cases, in one loop), `schedules` (when an activity is due, as steps), `guard` (the
run-time checks), `activities` (the scenes' events, the snapshots), `world.World` (the host API a
scene sees of its case), `writers` (where snapshots go as they are taken) and `deferred` (host
work run while the device steps)."""
