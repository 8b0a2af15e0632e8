"""Device side of inserting particles: how far up a set of new spheres must go to clear the
active particles of their world (`warpdfc.run.simulation.World.clearance_lift`).

A scene that inserts particles at an event (the print scene's batches from the piston, its
ready-made blocks) needs the lift at that stop, while the device waits for the host. On the host
it cost about as much as the rest of the event: the pair distances of every new sphere with the
active particles near it, a NumPy array of each, for every world in turn. Here one thread per
particle of the world (and query) skips those that are inactive or too low and checks the rest against the
new spheres; the largest lift needed comes back in one copy (a maximum: no order dependence).
Queries travel as one float64 array (the layout below), so that a stop's queries of every world
cost one copy each way and one launch (`warpdfc.run.simulation.Simulation.clearance_lifts`).
"""
from __future__ import annotations

import warp as wp

#: Layout of a query buffer of Q queries: first, for each query, the index where its block
#: starts; then the blocks. A block: the results (the largest lift needed, m, -inf where none;
#: the number of pairs that needed one), then the world's first particle and particle count, the
#: number of new spheres, the clearance gap (m) and the height at or below which particles are
#: left out (m), then (x, y, z, r) of each new sphere, m. Offsets within a block:
LIFT, PAIRS, FIRST, COUNT, NEW, GAP, FLOOR, SPHERES = 0, 1, 2, 3, 4, 5, 6, 7


@wp.kernel
def clearance_kernel(
    # State in:
    x_in: wp.array(dtype=wp.vec3d),
    # Model: the aggregate radius of every particle, m (float64, as the host's)
    radius: wp.array(dtype=wp.float64),
    # State in:
    active_in: wp.array(dtype=wp.int32),
    # Scratch: the queries in, each block's LIFT and PAIRS out
    query_out: wp.array(dtype=wp.float64),
):
    q, t = wp.tid()  # query q, the t-th particle of its world
    b = int(query_out[q])  # its block
    if t >= int(query_out[b + COUNT]):
        return
    j = int(query_out[b + FIRST]) + t
    if active_in[j] == 0:
        return
    xj = x_in[j]
    if xj[2] <= query_out[b + FLOOR]:
        return
    gap = query_out[b + GAP]
    best = wp.float64(0.0)
    pairs = int(0)
    for i in range(int(query_out[b + NEW])):
        k = b + SPHERES + 4 * i
        dx = query_out[k] - xj[0]
        dy = query_out[k + 1] - xj[1]
        d2 = dx * dx + dy * dy
        reach = query_out[k + 3] + radius[j] + gap
        L2 = reach * reach
        if d2 < L2:
            need = xj[2] + wp.sqrt(wp.max(L2 - d2, wp.float64(0.0))) - query_out[k + 2]
            if pairs == 0 or need > best:
                best = need
            pairs += 1
    if pairs > 0:
        wp.atomic_max(query_out, b + LIFT, best)
        wp.atomic_add(query_out, b + PAIRS, wp.float64(pairs))
