"""Verlet neighbour lists, built from a `wp.HashGrid`, and the near-wall masks made with them.

The list holds, per particle, the neighbours within a skin of contact; it is rebuilt only when
some particle has moved more than a quarter of the skin (in slow concrete flows, every few
thousand steps), which is what makes a step cheap. At each build every particle also gets a mask
of the wall contacts it could touch before the next build (`wall_cull_kernel`), so that the
force kernels skip the walls out of its reach.

Per-particle tables (the list, history slots) are indexed ``[slot, particle]``
(`warpdfc.engine.state.slot_table`).
"""
from __future__ import annotations

import functools

import warp as wp

from warpdfc.engine.periodic import PeriodicBox, periodic_funcs
from warpdfc.walls.device import BOX, Wall, wall_contact

#: Wall contacts per particle that the near-wall mask can describe (one bit each); the next
#: bit means "evaluate every wall contact" for scenes with more.
MASK_BITS = wp.constant(30)


@functools.cache
def neighbour_kernel(*, grouped: bool, insertion: bool, half: bool, shifted: bool = False, periodic: int = 0,
                     lees_edwards: bool = False):
    """Verlet-list build: for each particle, every other particle of its world whose outer
    sphere comes within `skin` of its own (with `half`, only those of higher index). Positions
    at the build go to `x_ref`; integration raises the rebuild flag once any particle has moved
    far enough since.

    Several worlds share one grid either `grouped` (Warp's grouped grid: a query visits only its
    world's points of a cell, found by two binary searches a cell) or `shifted`: the grid holds
    ``x + world_shift[world]`` (`shift_positions_kernel`), each world moved by whole cells so
    that worlds, which usually occupy the same region, land in different cells, and a query
    skips the few points of other worlds that share its cells (correct whatever the shifts).

    With a `periodic` axis mask (`warpdfc.engine.periodic`), a particle within reach of a
    periodic face also queries the grid at the images across it (up to 8 queries at a corner,
    Lees-Edwards' sliding z images included), and a neighbour is listed once, by the image
    within reach; the grid itself need not wrap with the box."""
    n_images = 27 if periodic else 1
    if periodic:
        image_query_point = periodic_funcs(periodic, lees_edwards)[2]

    @wp.kernel(module="unique")
    def build_neighbours(
        # Model:
        outer_radius: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        max_outer_radius: wp.float32,
        boxes: wp.array(dtype=PeriodicBox),
        # In:
        grid: wp.uint64,
        skin: wp.float32,
        world_shift: wp.array(dtype=wp.vec3d),
        # State in:
        x_in: wp.array(dtype=wp.vec3d),
        active_in: wp.array(dtype=wp.int32),
        time_in: wp.array(dtype=wp.float64),
        # State out:
        neighbours_out: wp.array2d(dtype=wp.int32),
        neighbour_count_out: wp.array(dtype=wp.int32),
        x_ref_out: wp.array(dtype=wp.vec3d),
        neighbour_overflow_out: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        xi = x_in[i]
        x_ref_out[i] = xi
        count = int(0)
        if wp.static(insertion):
            if active_in[i] == 0:
                neighbour_count_out[i] = 0
                return
        Ri = outer_radius[i]
        capacity = neighbours_out.shape[0]
        wi = world[i]
        reach_max = wp.float64(Ri + max_outer_radius + skin)
        for image in range(n_images):
            # the point queried: the particle, or where the images of the others across a
            # periodic face would come within reach of it
            q = xi
            if wp.static(periodic != 0):
                used = bool(True)
                q, used = image_query_point(xi, boxes[wi], time_in[0], wp.float64(reach_max), image)
                if not used:
                    continue
            # one query, set up once (a query loads its first cell's range when made)
            if wp.static(shifted):
                query = wp.hash_grid_query(grid, q + world_shift[wi], reach_max)
            elif wp.static(grouped):
                query = wp.hash_grid_query(grid, q, reach_max, wi)
            else:
                query = wp.hash_grid_query(grid, q, reach_max)
            j = int(0)
            while wp.hash_grid_query_next(query, j):
                if j == i:
                    continue
                if wp.static(shifted):
                    if world[j] != wi:
                        continue
                if wp.static(half):
                    if j < i:
                        continue
                if wp.static(insertion):
                    if active_in[j] == 0:
                        continue
                dx = wp.vec3f(x_in[j] - q)
                reach = Ri + outer_radius[j] + skin
                if wp.dot(dx, dx) < reach * reach:
                    if count < capacity:
                        neighbours_out[count, i] = j
                    count += 1
        if count > capacity:
            wp.atomic_max(neighbour_overflow_out, wi, count)
            count = capacity
        # ascending index: the forces are summed in an order that does not depend on the grid
        # or on when the list was built, so a world of a batch steps exactly as its case alone
        for a in range(1, count):
            key = neighbours_out[a, i]
            b = a - 1
            while b >= 0 and neighbours_out[b, i] > key:
                neighbours_out[b + 1, i] = neighbours_out[b, i]
                b -= 1
            neighbours_out[b + 1, i] = key
        neighbour_count_out[i] = count

    return build_neighbours


@wp.kernel(module="unique")
def shift_positions_kernel(
    # Model:
    world: wp.array(dtype=wp.int32),
    # In:
    world_shift: wp.array(dtype=wp.vec3d),
    # State in:
    x_in: wp.array(dtype=wp.vec3d),
    # Scratch:
    grid_x_out: wp.array(dtype=wp.vec3d),
):
    """The positions a `shifted` neighbour grid is built from: each world moved by its shift."""
    i = wp.tid()
    grid_x_out[i] = x_in[i] + world_shift[world[i]]


def eval_neighbour_list(kernel, model, state, grid: wp.HashGrid, *, cell: float, skin: float, shifted: bool,
                        world_shift: wp.array, grid_x: wp.array) -> None:
    """Build the grid (from `grid_x`, the shifted positions, when `shifted`) and the list of
    `state` with `kernel` (`neighbour_kernel`); `cell` and `skin` in m."""
    m, s = model, state
    if shifted:
        wp.launch(shift_positions_kernel, dim=m.n_particles, inputs=[m.world, world_shift, s.x], outputs=[grid_x],
                  device=m.device)
        grid.build(grid_x, cell)
    else:
        grid.build(s.x, cell, groups=m.world if m.features.grouped else None)
    wp.launch(kernel, dim=m.n_particles,
              inputs=[m.outer_radius, m.world, m.max_outer_radius, m.boxes, grid.id, skin, world_shift, s.x, s.active,
                      s.time],
              outputs=[s.neighbours, s.neighbour_count, s.x_ref, s.neighbour_overflow], device=m.device)


@functools.cache
def wall_cull_kernel(*, box_faces: int, insertion: bool = False, compact: bool = False):
    """At each neighbour-list build, mark per particle the wall contacts it could touch before
    the next build: a fixed wall farther than its reach plus the skin cannot be reached until
    the particle has moved half the skin (which triggers a build). A moving wall counts within
    a further `wall_margin`: the solver rebuilds before any wall has travelled that far (with
    `wall_margin` 0, moving walls always count).

    With `compact` (the CUDA path) the active particles with any wall within reach are also
    listed in `near_list` (the first `near_count[0]` entries; the caller zeroes the count),
    so that `wall_kernel` runs one thread per near-wall particle instead of one per particle:
    in the per-particle launch most warps had a few near-wall threads doing all the work. The
    order of the list follows the atomic increments and may change from build to build; each
    particle's wall forces are computed by one thread whatever its place, so the results do
    not depend on it."""

    @wp.kernel(module="unique")
    def cull_walls(
        # Model:
        walls: wp.array(dtype=Wall),
        walls_per_world: wp.int32,
        outer_radius: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        # In:
        skin: wp.float32,
        wall_margin: wp.float32,
        # State in:
        time_in: wp.array(dtype=wp.float64),
        x_in: wp.array(dtype=wp.vec3d),
        active_in: wp.array(dtype=wp.int32),
        # State out:
        wall_near_out: wp.array(dtype=wp.int32),
        # Scratch:
        near_list_out: wp.array(dtype=wp.int32),
        near_count_out: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        wid = world[i]
        R = outer_radius[i]
        t = time_in[0]
        mask = int(0)
        for k in range(walls_per_world):
            wall = walls[wid * walls_per_world + k]
            faces = int(1)
            if wp.static(box_faces > 1):
                if wall.kind == BOX and wall.inside == 1:
                    faces = 6
            moving = wp.length(wall.velocity) > 0.0
            reach = R + wall.padding + skin
            always = False
            if moving:
                reach = reach + wall_margin
                always = wall_margin <= 0.0
            for face in range(faces):
                bit = wall.slot + face
                if bit >= MASK_BITS:
                    mask = mask | (1 << MASK_BITS)  # beyond the mask: evaluate every contact
                else:
                    L, e_N, valid = wall_contact(wall, face, x_in[i], t)
                    if always or (valid and L < reach):
                        mask = mask | (1 << bit)
        wall_near_out[i] = mask
        if wp.static(compact):
            listed = mask != 0
            if wp.static(insertion):
                listed = listed and active_in[i] != 0
            if listed:
                near_list_out[wp.atomic_add(near_count_out, 0, 1)] = i

    return cull_walls


def eval_wall_masks(kernel, model, state, *, skin: float, wall_margin: float, near_list: wp.array,
                    near_count: wp.array) -> None:
    """The near-wall masks of `state` (and with a `compact` `kernel`, the near-wall list in
    `near_list`, its length in `near_count`, zeroed here first); `skin`, `wall_margin` in m."""
    m, s = model, state
    near_count.zero_()
    wp.launch(kernel, dim=m.n_particles,
              inputs=[m.walls, m.walls_per_world, m.outer_radius, m.world, skin, wall_margin, s.time, s.x, s.active],
              outputs=[s.wall_near, near_list, near_count], device=m.device)
