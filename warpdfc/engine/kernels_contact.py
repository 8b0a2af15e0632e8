"""Contact kernels: Verlet neighbour lists (built from a `wp.HashGrid`), particle pairs and
particle-wall contacts.

The list holds, per particle, the neighbours within a skin of contact; it is rebuilt only
when some particle has moved more than half the skin (in slow concrete flows, every few
thousand steps), which is what makes a step cheap. Both force kernels are gathers: one thread per particle sums the forces on its own particle, so no
atomics are needed and results do not depend on thread order. Every pair is evaluated twice, once
from each side, with the same law (`warpdfc.physics.law.dfc_stress`); action-reaction holds to float32
round-off. Contact history is private to the thread that owns the particle: particle i keeps, in
K fixed slots, the neighbour id, the stored tangential strain and the step at which the slot was
last used (and, when the material asks for them, the time at rest of structural build-up and the
rolling-resistance spring). A slot not used in the previous step is free. Without build-up,
static friction or rolling resistance only hard contacts take a slot; with any of them, every
contact does (`all_contacts`).

Per-particle tables (neighbour list, history slots) are indexed ``[slot, particle]``; on GPUs they
are stored slot-major, so that neighbouring threads read neighbouring addresses (coalesced), on
the CPU particle-major, so that the one thread that walks a particle's slots reads one or two
cache lines (`warpdfc.engine.model.slot_table`).

Kernels are specialised at compile time (`wp.static`) for the features a scene needs, so a scene
without history or spin compiles and launches none of that code. `pair_kernel` and `wall_kernel`
return one kernel per feature combination; each is compiled once and cached on disk by Warp.
"""
from __future__ import annotations

import functools

import warp as wp

from warpdfc.physics.law import (Material, dfc_stress, half_log_ratio, log_ratio, rest_since, rest_since_strained,
                                 rolling_moment, structure_step, viscous_tensors)
from warpdfc.walls.device import BOX, Wall, wall_contact

PI = wp.constant(3.14159265358979)
#: A slot's step stamp before first use: older than any previous step.
STALE = -1000
#: Module options of the force kernels. Fast math (cheaper division, square root and log) acts
#: on CUDA builds only (Warp 1.19 does not pass it to the CPU compiler); the law tests against
#: the float64 oracle hold with it (their tolerance is float32 round-off, 2e-4 relative). No
#: adjoint code: nothing differentiates these kernels, and it halves their compile time.
FORCE_KERNEL_OPTIONS = {"fast_math": True, "enable_backward": False}
#: Threshold strain handed to the law when a pair is not in hard contact (below any strain).
NOT_HARD = wp.constant(-1.0e30)


@functools.cache
def neighbour_kernel(*, grouped: bool, insertion: bool, half: bool, shifted: bool = False):
    """Verlet-list build: for each particle, every other particle of its world whose outer
    sphere comes within `skin` of its own (with `half`, only those of higher index). Positions at the build go to `x_ref`; integration
    raises the rebuild flag once any particle has moved more than skin/2 since.

    Several worlds share one grid either `grouped` (Warp's grouped grid: a query visits only its
    world's points of a cell, found by two binary searches a cell) or `shifted`: the grid holds
    ``x + world_shift[world]`` (`shift_positions_kernel`), each world moved by whole cells so
    that worlds, which usually occupy the same region, land in different cells, and a query
    skips the few points of other worlds that share its cells (correct whatever the shifts)."""

    @wp.kernel(module="unique")
    def build_neighbours(
        grid: wp.uint64,
        outer_radius: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        max_outer_radius: wp.float32,
        skin: wp.float32,
        x: wp.array(dtype=wp.vec3d),
        active: wp.array(dtype=wp.int32),
        world_shift: wp.array(dtype=wp.vec3d),
        neighbours: wp.array2d(dtype=wp.int32),
        neighbour_count: wp.array(dtype=wp.int32),
        x_ref: wp.array(dtype=wp.vec3d),
        overflow: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        xi = x[i]
        x_ref[i] = xi
        count = int(0)
        if wp.static(insertion):
            if active[i] == 0:
                neighbour_count[i] = 0
                return
        Ri = outer_radius[i]
        capacity = neighbours.shape[0]
        wi = world[i]
        reach_max = wp.float64(Ri + max_outer_radius + skin)
        # one query, set up once (a query loads its first cell's range when made)
        if wp.static(shifted):
            query = wp.hash_grid_query(grid, xi + world_shift[wi], reach_max)
        elif wp.static(grouped):
            query = wp.hash_grid_query(grid, xi, reach_max, wi)
        else:
            query = wp.hash_grid_query(grid, xi, reach_max)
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
                if active[j] == 0:
                    continue
            dx = wp.vec3f(x[j] - xi)
            reach = Ri + outer_radius[j] + skin
            if wp.dot(dx, dx) < reach * reach:
                if count < capacity:
                    neighbours[count, i] = j
                count += 1
        if count > capacity:
            wp.atomic_max(overflow, wi, count)
            count = capacity
        # ascending index: the forces are summed in an order that does not depend on the grid
        # or on when the list was built, so a world of a batch steps exactly as its case alone
        for a in range(1, count):
            key = neighbours[a, i]
            b = a - 1
            while b >= 0 and neighbours[b, i] > key:
                neighbours[b + 1, i] = neighbours[b, i]
                b -= 1
            neighbours[b + 1, i] = key
        neighbour_count[i] = count

    return build_neighbours


@wp.kernel(module="unique")
def shift_positions_kernel(
    x: wp.array(dtype=wp.vec3d),
    world: wp.array(dtype=wp.int32),
    world_shift: wp.array(dtype=wp.vec3d),
    shifted: wp.array(dtype=wp.vec3d),
):
    """The positions a `shifted` neighbour grid is built from: each world moved by its shift."""
    i = wp.tid()
    shifted[i] = x[i] + world_shift[world[i]]


@functools.cache
def pair_kernel(*, history: bool, spin: bool, insertion: bool, track_energy: bool, half: bool, implicit: bool,
                all_contacts: bool = False, build_up: bool = False, rolling: bool = False, thixotropy: bool = False,
                walls: bool = False, box_faces: int = 1, rest_strain: bool = False, series_log: bool = True,
                max_registers: int | None = None, prefetch: bool = False):
    """The particle-pair force kernel for one combination of features (over the Verlet list).

    `all_contacts`: every contact keeps a history slot (for static friction, build-up and
    rolling), not only hard ones. `build_up`: slots carry the time at rest; with `rest_strain`
    also the strain accumulated while flowing (`warpdfc.physics.law.rest_since_strained`). `rolling`: slots
    carry the rolling-resistance spring (needs `spin`). `thixotropy`: slots carry
    the structural parameter lambda; a new contact takes the mean lambda of its two particles'
    contacts of the step before (`structure_mean`), and each particle sums its contacts' new
    lambda (`structure_sum`, `structure_count`) for the next step's mean.

    With `half` (the CPU choice) each pair is evaluated once, by its lower-index particle, which
    adds the reaction to the other with atomics: half the law evaluations of the gather. On the
    CPU threads run one after another, so the result is still deterministic. Without `half`
    (the GPU choice) it is a pure gather. The caller zeroes `force`/`torque` first for `half`.

    With `implicit`, each particle also sums the linearised viscous resistance of its contacts
    (`damping`, `damping_rot`), which the integrator treats implicitly.

    With `walls` (the CPU choice) each particle also adds its wall contacts (`wall_contacts_func`),
    and `wall_kernel` is not launched: a near-wall particle's data are then read once, in
    order, rather than again by a second kernel that visits the near-wall particles scattered
    through memory.

    `series_log`: the normal strain ``ln(L / L0)`` by `half_log_ratio`'s series (the CPU choice:
    no library call in the contact loop) or by ``wp.log`` (CUDA: with fast math a hardware
    approximation, cheaper than the series' division and polynomial).

    `max_registers`: a cap on the registers a CUDA thread may use (``__maxnreg__``; None: the
    compiler's choice), which trades spills for more resident warps. `prefetch`: load the next
    neighbour's index, centre and radius before evaluating the current one (software pipelining
    of the gather; the same forces)."""
    if walls:
        wall_contacts = wall_contacts_func(history=history, spin=spin, track_energy=track_energy,
                                           box_faces=box_faces, implicit=implicit, build_up=build_up,
                                           rolling=rolling, thixotropy=thixotropy, out_of_line=True,
                                           rest_strain=rest_strain, series_log=series_log)

    @wp.kernel(module="unique", module_options=FORCE_KERNEL_OPTIONS,
               **({"cuda_max_registers": int(max_registers)} if max_registers else {}))
    def pair_forces(
        # model (static)
        outer_radius: wp.array(dtype=wp.float32),
        aggregate_radius: wp.array(dtype=wp.float32),
        mortar_thickness: wp.array(dtype=wp.float32),
        inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        materials: wp.array(dtype=Material),
        materials_per_world: wp.int32,
        dt: wp.float32,
        # neighbours
        neighbours: wp.array2d(dtype=wp.int32),
        neighbour_count: wp.array(dtype=wp.int32),
        # state (read)
        x: wp.array(dtype=wp.vec3d),
        v: wp.array(dtype=wp.vec3f),
        w: wp.array(dtype=wp.vec3f),
        active: wp.array(dtype=wp.int32),
        step: wp.array(dtype=wp.int32),
        # state (read and written by the owning thread only)
        hist_id: wp.array2d(dtype=wp.int32),
        hist_eps: wp.array2d(dtype=wp.vec3d),
        hist_stamp: wp.array2d(dtype=wp.int32),
        hist_rest: wp.array2d(dtype=wp.int32),
        hist_strain: wp.array2d(dtype=wp.float64),
        hist_roll: wp.array2d(dtype=wp.vec3d),
        hist_lambda: wp.array2d(dtype=wp.float64),
        structure_mean: wp.array(dtype=wp.float32),
        energy: wp.array(dtype=wp.vec3d),
        # outputs
        force: wp.array(dtype=wp.vec3f),
        torque: wp.array(dtype=wp.vec3f),
        overflow: wp.array(dtype=wp.int32),
        damping: wp.array(dtype=wp.mat33f),
        damping_rot: wp.array(dtype=wp.mat33f),
        structure_sum: wp.array(dtype=wp.float32),
        structure_count: wp.array(dtype=wp.int32),
        # walls (read only with `walls`)
        wall_rows: wp.array(dtype=Wall),
        walls_per_world: wp.int32,
        time: wp.array(dtype=wp.float64),
        wall_hist: wp.array2d(dtype=wp.vec3d),
        wall_rest: wp.array2d(dtype=wp.int32),
        wall_strain: wp.array2d(dtype=wp.float64),
        wall_roll: wp.array2d(dtype=wp.vec3d),
        wall_lambda: wp.array2d(dtype=wp.float64),
        wall_near: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        f = wp.vec3f(0.0)
        m = wp.vec3f(0.0)
        D = wp.mat33f(0.0)
        K = wp.mat33f(0.0)
        lam_sum = float(0.0)
        lam_count = int(0)
        if wp.static(insertion):
            if active[i] == 0:
                if wp.static(not half):
                    force[i] = f
                    if wp.static(spin):
                        torque[i] = m
                    if wp.static(implicit):
                        damping[i] = D
                        if wp.static(spin):
                            damping_rot[i] = K
                return
        xi = x[i]
        Ri = outer_radius[i]
        ri = aggregate_radius[i]
        hi = mortar_thickness[i]
        vi = v[i]
        wi = wp.vec3f(0.0)
        if wp.static(spin):
            wi = w[i]
        mat = materials[world[i] * materials_per_world]
        now = step[0]
        n_slots = int(0)
        if wp.static(history):
            n_slots = hist_id.shape[0]
        dissipated = float(0.0)
        stored = float(0.0)

        count = neighbour_count[i]
        # with `prefetch`, the next neighbour's index, centre and radius are loaded before this
        # one's law is evaluated, so that their latency overlaps the arithmetic
        j_next = int(0)
        x_next = wp.vec3d(0.0)
        R_next = float(0.0)
        if wp.static(prefetch):
            if count > 0:
                j_next = neighbours[0, i]
                x_next = x[j_next]
                R_next = outer_radius[j_next]
        for k in range(count):
            j = j_next
            Rj = R_next
            xj = x_next
            if wp.static(prefetch):
                if k + 1 < count:
                    j_next = neighbours[k + 1, i]
                    x_next = x[j_next]
                    R_next = outer_radius[j_next]
            else:
                j = neighbours[k, i]
                Rj = outer_radius[j]
                xj = x[j]
            dx = wp.vec3f(xj - xi)  # float64 difference, then float32: the offset is small
            L2 = wp.dot(dx, dx)
            R_sum = Ri + Rj
            if L2 >= R_sum * R_sum or L2 == 0.0:
                continue
            L = wp.sqrt(L2)
            inv_L = 1.0 / L
            e_N = dx * inv_L
            rj = aggregate_radius[j]
            L0 = R_sum - 0.5 * (hi + mortar_thickness[j])
            eps_N = float(0.0)
            if wp.static(series_log):
                eps_N = half_log_ratio(L2, L0 * L0)  # from L^2: need not wait for the square root
            else:
                eps_N = wp.log(L / L0)
            # the threshold strain is only needed (and its log only paid) in hard contact
            eps_a = NOT_HARD
            if L < ri + rj:
                eps_a = wp.log((ri + rj) / L0)
            a_i = 0.5 * (Ri * Ri - Rj * Rj + L2) * inv_L
            a_j = L - a_i
            area = PI * wp.max(Ri * Ri - a_i * a_i, 0.0)
            # contact-point velocity of j relative to i: u_j - u_i with u_i = v_i + w_i x (a_i e_N)
            # and u_j = v_j - w_j x (a_j e_N), in one cross product
            du = v[j] - vi
            wj = wp.vec3f(0.0)
            if wp.static(spin):
                wj = w[j]
                du = du - wp.cross(a_i * wi + a_j * wj, e_N)
            de = du * inv_L

            eps_T = wp.vec3d(0.0)
            since = now  # a new contact starts its time at rest now
            flow_strain = wp.float64(0.0)  # and has not flowed yet
            spring = wp.vec3d(0.0)
            lam = wp.float64(0.0)
            if wp.static(thixotropy):  # a new contact inherits its particles' structure
                lam = wp.float64(0.5 * (structure_mean[i] + structure_mean[j]))
            slot = int(-1)
            if wp.static(history):
                if wp.static(all_contacts) or eps_N < eps_a:
                    free = int(-1)
                    for s in range(n_slots):
                        stamp = hist_stamp[s, i]
                        if stamp >= now - 1 and hist_id[s, i] == j:
                            slot = s
                            eps_T = hist_eps[s, i]
                            if wp.static(build_up):
                                since = hist_rest[s, i]
                            if wp.static(rest_strain):
                                flow_strain = hist_strain[s, i]
                            if wp.static(rolling):
                                spring = hist_roll[s, i]
                            if wp.static(thixotropy):
                                lam = hist_lambda[s, i]
                            break
                        if free < 0 and stamp < now - 1:
                            free = s
                    if slot < 0:
                        slot = free
                        if free < 0:
                            wp.atomic_add(overflow, world[i], 1)
            s_tot, eps_T_new, diss, eta, flowing, s_N, gdot = dfc_stress(
                mat, eps_N, eps_a, e_N, de, eps_T, dt, mat.A_thix * float(now - since) * dt, float(lam))
            if wp.static(thixotropy):
                if mat.T_floc > 0.0:
                    lam = structure_step(mat, lam, gdot, dt)
                else:
                    lam = wp.float64(0.0)
                lam_sum += float(lam)
                lam_count += 1
                if wp.static(half):
                    wp.atomic_add(structure_sum, j, float(lam))
                    wp.atomic_add(structure_count, j, 1)
            M_roll = wp.vec3f(0.0)
            roll_damped = float(0.0)
            if wp.static(rolling):
                # rolling radius a_i a_j / (a_i + a_j) = a_i a_j / L; pair inertia j_i j_j / (j_i + j_j)
                j_i = inertia[i]
                j_j = inertia[j]
                M_roll, spring, roll_damped = rolling_moment(mat, spring, wi - wj, e_N, -area * s_N,
                                                             wp.max(a_i * a_j * inv_L, 0.0),
                                                             j_i * j_j / (j_i + j_j), dt)
            if wp.static(implicit):
                D_ij, T_ij = viscous_tensors(mat, eta, area, L, e_N)
                D = D + D_ij
                if wp.static(spin):
                    K = K + (a_i * a_i) * T_ij
                if wp.static(half):
                    wp.atomic_add(damping, j, D_ij)
                    if wp.static(spin):
                        wp.atomic_add(damping_rot, j, (a_j * a_j) * T_ij)
            if wp.static(history):
                if slot >= 0:
                    hist_id[slot, i] = j
                    hist_eps[slot, i] = eps_T_new
                    hist_stamp[slot, i] = now
                    if wp.static(rest_strain):
                        since, flow_strain = rest_since_strained(mat, since, flow_strain, now, flowing, gdot, dt)
                        hist_rest[slot, i] = since
                        hist_strain[slot, i] = flow_strain
                    elif wp.static(build_up):
                        hist_rest[slot, i] = rest_since(since, now, flowing)
                    if wp.static(rolling):
                        hist_roll[slot, i] = spring
                    if wp.static(thixotropy):
                        hist_lambda[slot, i] = lam
            F = area * s_tot
            f = f + F
            arm = wp.vec3f(0.0)  # e_N x F: the moments of F on i and j are a_i and a_j times it
            if wp.static(spin):
                arm = wp.cross(e_N, F)
                m = m + a_i * arm + M_roll
            if wp.static(half):
                wp.atomic_sub(force, j, F)
                if wp.static(spin):
                    wp.atomic_add(torque, j, a_j * arm - M_roll)
            if wp.static(track_energy):
                # the pair's power into dissipation and elastic storage; a gather books half
                # of it here and the other half from j's thread
                share = float(1.0)
                if wp.static(not half):
                    share = 0.5
                dissipated += share * area * L * diss
                stored += share * area * L * (wp.dot(s_tot, de) - diss)
                if wp.static(rolling):
                    # the couple's power taken from the spins: -M_roll . (w_i - w_j)
                    dissipated += share * roll_damped
                    stored += share * (-wp.dot(M_roll, wi - wj) - roll_damped)

        if wp.static(thixotropy):
            if wp.static(half):
                wp.atomic_add(structure_sum, i, lam_sum)
                wp.atomic_add(structure_count, i, lam_count)
            else:
                structure_sum[i] = lam_sum
                structure_count[i] = lam_count
        supplied = float(0.0)
        if wp.static(walls):
            near = wall_near[i]
            if near != 0:
                f_w, m_w, D_w, K_w, dissipated_w, stored_w, supplied = wall_contacts(
                    i, near, wall_rows, walls_per_world, world[i], ri, hi, inertia, materials, materials_per_world,
                    dt, time[0], xi, vi, wi, wall_hist, wall_rest, wall_strain, step, wall_roll, wall_lambda,
                    structure_mean, structure_sum, structure_count)
                f = f + f_w
                m = m + m_w
                D = D + D_w
                K = K + K_w
                dissipated += dissipated_w
                stored += stored_w
        if wp.static(half):
            wp.atomic_add(force, i, f)
            if wp.static(spin):
                wp.atomic_add(torque, i, m)
            if wp.static(implicit):
                wp.atomic_add(damping, i, D)
                if wp.static(spin):
                    wp.atomic_add(damping_rot, i, K)
        else:
            force[i] = f
            if wp.static(spin):
                torque[i] = m
            if wp.static(implicit):
                damping[i] = D
                if wp.static(spin):
                    damping_rot[i] = K
        if wp.static(track_energy):
            e = energy[i]
            energy[i] = wp.vec3d(e[0] + wp.float64(dissipated * dt), e[1] + wp.float64(stored * dt),
                                 e[2] + wp.float64(supplied * dt))

    return pair_forces


@wp.kernel(module="unique")
def structure_mean_kernel(
    structure_sum: wp.array(dtype=wp.float32),
    structure_count: wp.array(dtype=wp.int32),
    structure_mean: wp.array(dtype=wp.float32),
):
    """Before a step's contacts: each particle's mean structural parameter over its contacts of
    the step before (kept when it had none), what its new contacts inherit; the sums restart."""
    i = wp.tid()
    count = structure_count[i]
    if count > 0:
        structure_mean[i] = structure_sum[i] / float(count)
    structure_sum[i] = 0.0
    structure_count[i] = 0


#: Wall contacts per particle that the near-wall mask can describe (one bit each); the next
#: bit means "evaluate every wall contact" for scenes with more.
MASK_BITS = wp.constant(30)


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
    most warps of the per-particle launch had a few near-wall threads doing all the work (6 %
    of warp slots active on the bed). The order of the list follows the atomic increments and
    may change from build to build; each particle's wall forces are computed by one thread
    whatever its place, so the results do not depend on it."""

    @wp.kernel(module="unique")
    def cull_walls(
        walls: wp.array(dtype=Wall),
        walls_per_world: wp.int32,
        outer_radius: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        skin: wp.float32,
        wall_margin: wp.float32,
        time: wp.array(dtype=wp.float64),
        x: wp.array(dtype=wp.vec3d),
        active: wp.array(dtype=wp.int32),
        wall_near: wp.array(dtype=wp.int32),
        near_list: wp.array(dtype=wp.int32),
        near_count: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        wid = world[i]
        R = outer_radius[i]
        t = time[0]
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
                    L, e_N, valid = wall_contact(wall, face, x[i], t)
                    if always or (valid and L < reach):
                        mask = mask | (1 << bit)
        wall_near[i] = mask
        if wp.static(compact):
            listed = mask != 0
            if wp.static(insertion):
                listed = listed and active[i] != 0
            if listed:
                near_list[wp.atomic_add(near_count, 0, 1)] = i

    return cull_walls


@functools.cache
def wall_contacts_func(*, history: bool, spin: bool, track_energy: bool, box_faces: int, implicit: bool,
                       build_up: bool, rolling: bool, thixotropy: bool, out_of_line: bool, rest_strain: bool = False,
                       series_log: bool = True):
    """The wall contacts of one particle, as a function shared by `wall_kernel` and, on the CPU,
    `pair_kernel` (which then evaluates a particle's walls while its data are in cache).

    Returns (force, moment, D, K, dissipated, stored, supplied): the sums over the particle's
    wall contacts of the force (N) and moment (N m) on it, the linearised viscous resistance
    (with `implicit`) and the powers (W) into dissipation and elastic storage and supplied by
    moving walls (with `track_energy`). With `thixotropy` it adds each contact's structural
    parameter to `structure_sum`/`structure_count`. `out_of_line` (for the CPU pair kernel): not
    inlined, where inlined it crowds the registers of the pair loop and the step is slower; the
    wall kernel leaves the choice to the compiler."""

    @wp.func(name=f"wall_contacts_h{int(history)}s{int(spin)}e{int(track_energy)}b{box_faces}i{int(implicit)}"
                  f"u{int(build_up)}r{int(rolling)}t{int(thixotropy)}o{int(out_of_line)}c{int(rest_strain)}"
                  f"l{int(series_log)}",
             inline=False if out_of_line else None)
    def wall_contacts(
        i: wp.int32,
        near: wp.int32,
        walls: wp.array(dtype=Wall),
        walls_per_world: wp.int32,
        wid: wp.int32,
        r: wp.float32,
        h: wp.float32,
        inertia: wp.array(dtype=wp.float32),
        materials: wp.array(dtype=Material),
        materials_per_world: wp.int32,
        dt: wp.float32,
        t: wp.float64,
        xi: wp.vec3d,
        vi: wp.vec3f,
        wi: wp.vec3f,
        wall_hist: wp.array2d(dtype=wp.vec3d),
        wall_rest: wp.array2d(dtype=wp.int32),
        wall_strain: wp.array2d(dtype=wp.float64),
        step: wp.array(dtype=wp.int32),
        wall_roll: wp.array2d(dtype=wp.vec3d),
        wall_lambda: wp.array2d(dtype=wp.float64),
        structure_mean: wp.array(dtype=wp.float32),
        structure_sum: wp.array(dtype=wp.float32),
        structure_count: wp.array(dtype=wp.int32),
    ):
        every = (near & (1 << MASK_BITS)) != 0
        R = r + h
        f = wp.vec3f(0.0)
        m = wp.vec3f(0.0)
        D = wp.mat33f(0.0)
        K = wp.mat33f(0.0)
        dissipated = float(0.0)
        stored = float(0.0)
        supplied = float(0.0)
        for k in range(walls_per_world):
            wall = walls[wid * walls_per_world + k]
            faces = int(1)
            if wp.static(box_faces > 1):
                if wall.kind == BOX and wall.inside == 1:
                    faces = 6
            for face in range(faces):
                if not every:
                    if (near & (1 << (wall.slot + face))) == 0:
                        continue
                L, e_N, valid = wall_contact(wall, face, xi, t)
                p = wall.padding
                if valid and L < R + p:
                    # a centre past the core surface still gets a finite (hard) strain
                    L = wp.max(L, 0.05 * r)
                    L0 = r + 0.5 * h + p
                    eps_N = float(0.0)
                    if wp.static(series_log):
                        eps_N = log_ratio(L, L0)
                    else:
                        eps_N = wp.log(L / L0)
                    eps_a = NOT_HARD
                    if L < r:
                        eps_a = wp.log(r / L0)
                    a = L - p
                    area = PI * R * R
                    if a >= 0.0:
                        area = PI * wp.max(R * R - a * a, 0.0)
                    u_p = vi
                    if wp.static(spin):
                        u_p = u_p + wp.cross(wi, a * e_N)
                    de = (wall.velocity - u_p) / L
                    mat = materials[wid * materials_per_world + wall.material]
                    hs = wall.slot + face
                    eps_T = wp.vec3d(0.0)
                    if wp.static(history):
                        eps_T = wall_hist[hs, i]
                    build = float(0.0)
                    since = int(0)
                    now = int(0)
                    if wp.static(build_up):
                        # wall_rest holds (step the contact came to rest) + 1; 0 marks no contact
                        now = step[0]
                        since = wall_rest[hs, i] - 1
                        if since < 0:
                            since = now
                        build = mat.A_thix * float(now - since) * dt
                    lam = wp.float64(0.0)
                    if wp.static(thixotropy):
                        lam = wall_lambda[hs, i]
                        if lam < wp.float64(0.0):  # a new wall contact inherits the particle's structure
                            lam = wp.float64(structure_mean[i])
                    s_tot, eps_T_new, diss, eta, flowing, s_N, gdot = dfc_stress(
                        mat, eps_N, eps_a, e_N, de, eps_T, dt, build, float(lam))
                    if wp.static(thixotropy):
                        if mat.T_floc > 0.0:
                            lam = structure_step(mat, lam, gdot, dt)
                        else:
                            lam = wp.float64(0.0)
                        wall_lambda[hs, i] = lam
                        # after the pair kernel of this step, which wrote or summed these already
                        wp.atomic_add(structure_sum, i, float(lam))
                        wp.atomic_add(structure_count, i, 1)
                    if wp.static(rest_strain):
                        since, flow_strain = rest_since_strained(mat, since, wall_strain[hs, i], now, flowing, gdot,
                                                                 dt)
                        wall_rest[hs, i] = since + 1
                        wall_strain[hs, i] = flow_strain
                    elif wp.static(build_up):
                        wall_rest[hs, i] = rest_since(since, now, flowing) + 1
                    M_roll = wp.vec3f(0.0)
                    roll_damped = float(0.0)
                    if wp.static(rolling):
                        # a wall does not spin; rolling radius: the arm a; inertia: the particle's
                        M_roll, spring, roll_damped = rolling_moment(mat, wall_roll[hs, i], wi, e_N, -area * s_N,
                                                                     wp.max(a, 0.0), inertia[i], dt)
                        wall_roll[hs, i] = spring
                    if wp.static(implicit):
                        D_w, T_w = viscous_tensors(mat, eta, area, L, e_N)
                        D = D + D_w
                        K = K + (a * a) * T_w
                    if wp.static(history):
                        wall_hist[hs, i] = eps_T_new
                    F = area * s_tot
                    f = f + F
                    if wp.static(spin):
                        m = m + wp.cross(a * e_N, F) + M_roll
                    if wp.static(track_energy):
                        dissipated += area * L * diss + roll_damped
                        stored += area * L * (wp.dot(s_tot, de) - diss) - wp.dot(M_roll, wi) - roll_damped
                        supplied += wp.dot(F, wall.velocity)
                else:
                    hs = wall.slot + face
                    if wp.static(history):
                        old = wall_hist[hs, i]
                        if wp.length_sq(old) != wp.float64(0.0):
                            wall_hist[hs, i] = wp.vec3d(0.0)
                    if wp.static(build_up):
                        if wall_rest[hs, i] != 0:
                            wall_rest[hs, i] = 0
                    if wp.static(rest_strain):
                        if wall_strain[hs, i] != wp.float64(0.0):
                            wall_strain[hs, i] = wp.float64(0.0)
                    if wp.static(thixotropy):
                        if wall_lambda[hs, i] >= wp.float64(0.0):
                            wall_lambda[hs, i] = wp.float64(-1.0)
                    if wp.static(rolling):
                        old_roll = wall_roll[hs, i]
                        if wp.length_sq(old_roll) != wp.float64(0.0):
                            wall_roll[hs, i] = wp.vec3d(0.0)
        return f, m, D, K, dissipated, stored, supplied

    return wall_contacts


@functools.cache
def wall_kernel(*, history: bool, spin: bool, insertion: bool, track_energy: bool, box_faces: int, implicit: bool,
                build_up: bool = False, rolling: bool = False, thixotropy: bool = False, rest_strain: bool = False,
                compact: bool = False, series_log: bool = True):
    """The particle-wall force kernel; adds to the forces the pair kernel wrote (the CUDA path:
    on the CPU the pair kernel evaluates the walls itself, see `pair_kernel`).

    `box_faces` is the most contacts one wall can give (6 with an inside box, else 1). Each
    wall contact has its own history slot (tangential strain; time at rest with `build_up`, and
    the strain accumulated while flowing with `rest_strain`;
    rolling spring with `rolling`; structural parameter with `thixotropy`, -1 when there is no
    contact: a new one takes the particle's mean), reset when the particle leaves the wall.

    With `compact`, thread t takes the t-th particle of the near-wall list that `wall_cull_kernel`
    made at the last list build (threads past its length return at once); without, thread i
    takes particle i and returns when no wall is within its reach."""
    wall_contacts = wall_contacts_func(history=history, spin=spin, track_energy=track_energy, box_faces=box_faces,
                                       implicit=implicit, build_up=build_up, rolling=rolling, thixotropy=thixotropy,
                                       out_of_line=False, rest_strain=rest_strain, series_log=series_log)

    @wp.kernel(module="unique", module_options=FORCE_KERNEL_OPTIONS)
    def wall_forces(
        walls: wp.array(dtype=Wall),
        walls_per_world: wp.int32,
        aggregate_radius: wp.array(dtype=wp.float32),
        mortar_thickness: wp.array(dtype=wp.float32),
        inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        materials: wp.array(dtype=Material),
        materials_per_world: wp.int32,
        dt: wp.float32,
        time: wp.array(dtype=wp.float64),
        x: wp.array(dtype=wp.vec3d),
        v: wp.array(dtype=wp.vec3f),
        w: wp.array(dtype=wp.vec3f),
        active: wp.array(dtype=wp.int32),
        wall_hist: wp.array2d(dtype=wp.vec3d),
        wall_rest: wp.array2d(dtype=wp.int32),
        wall_strain: wp.array2d(dtype=wp.float64),
        step: wp.array(dtype=wp.int32),
        wall_roll: wp.array2d(dtype=wp.vec3d),
        wall_lambda: wp.array2d(dtype=wp.float64),
        structure_mean: wp.array(dtype=wp.float32),
        energy: wp.array(dtype=wp.vec3d),
        wall_near: wp.array(dtype=wp.int32),
        near_list: wp.array(dtype=wp.int32),
        near_count: wp.array(dtype=wp.int32),
        force: wp.array(dtype=wp.vec3f),
        torque: wp.array(dtype=wp.vec3f),
        damping: wp.array(dtype=wp.mat33f),
        damping_rot: wp.array(dtype=wp.mat33f),
        structure_sum: wp.array(dtype=wp.float32),
        structure_count: wp.array(dtype=wp.int32),
    ):
        i = wp.tid()
        if wp.static(compact):
            if i >= near_count[0]:
                return
            i = near_list[i]
        elif wp.static(insertion):
            if active[i] == 0:
                return
        near = wall_near[i]
        if near == 0:
            return  # no wall within reach until the next neighbour-list build
        wi = wp.vec3f(0.0)
        if wp.static(spin):
            wi = w[i]
        f, m, D, K, dissipated, stored, supplied = wall_contacts(
            i, near, walls, walls_per_world, world[i], aggregate_radius[i], mortar_thickness[i], inertia, materials,
            materials_per_world, dt, time[0], x[i], v[i], wi, wall_hist, wall_rest, wall_strain, step, wall_roll,
            wall_lambda, structure_mean, structure_sum, structure_count)
        force[i] = force[i] + f
        if wp.static(spin):
            torque[i] = torque[i] + m
        if wp.static(implicit):
            damping[i] = damping[i] + D
            if wp.static(spin):
                damping_rot[i] = damping_rot[i] + K
        if wp.static(track_energy):
            e = energy[i]
            energy[i] = wp.vec3d(
                e[0] + wp.float64(dissipated * dt), e[1] + wp.float64(stored * dt), e[2] + wp.float64(supplied * dt)
            )

    return wall_forces
