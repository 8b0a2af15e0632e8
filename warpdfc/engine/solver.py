"""`Solver`: advances a `Model`/`State` pair by whole steps, launching only the kernels that
`Features` asks for: neighbour grid, pair forces, wall forces (when there are walls), integration.

The step is captured once in a graph and replayed (`wp.ScopedCapture`), on CUDA and on the CPU. Nothing here looks at the scene kind.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import warp as wp

from warpdfc.engine.kernels_contact import (neighbour_kernel, pair_kernel, shift_positions_kernel,
                                            structure_mean_kernel, wall_cull_kernel, wall_kernel)
from warpdfc.engine.kernels_integrate import integrate_kernel, verlet_kick_kernel
from warpdfc.engine.model import Model, State, resize_history, slot_table
from warpdfc.physics.tolerances import (CHUNK, CPU_CHUNK, CPU_SKIN_FRACTION, CPU_SMALL_SKIN_PARTICLES, LOOK_AHEAD_CHUNKS,
                                  SKIN_FRACTION, WALL_MARGIN_SKINS)

#: Largest number of hash-grid cells per axis (the grid wraps beyond ``dims * cell``).
MAX_GRID_DIM = 128


#: Per-axis steps of the R2 low-discrepancy sequence (powers of 1/phi_3, phi_3 = 1.22074... the
#: plastic number): world k's grid shift is frac(k alpha) of the grid's cells on each axis, which
#: spreads any number of worlds evenly over the grid (`world_shifts`).
R2_ALPHA = np.array([0.8191725133961645, 0.6710436067037893, 0.5497004779019703])


def world_shifts(n_worlds: int, dims, cell: float) -> np.ndarray:
    """(W, 3) shifts (m, whole cells) that a `shifted` neighbour grid adds to each world's
    positions: world 0 stays where it is, the others are spread over the grid's cells, so that
    worlds occupying the same region of space (a sweep of one scene) hash to different cells."""
    frac = (np.arange(n_worlds)[:, None] * R2_ALPHA[None, :]) % 1.0
    return np.floor(frac * np.asarray(dims, float)[None, :]) * cell


def grid_dims(extent: np.ndarray, cell: float, n_particles: int) -> tuple[int, int, int]:
    """Cells per axis: enough to cover `extent` (m) without wrapping where that is affordable,
    and no more cells than a few per particle (clearing cells costs time every build)."""
    want = np.ceil(np.maximum(extent, cell) / cell).astype(int) + 1
    budget = max(8**3, 4 * n_particles)
    while np.prod(want.astype(float)) > budget and want.max() > 8:
        want = np.maximum(8, np.ceil(want * 0.8).astype(int))
    return tuple(int(min(MAX_GRID_DIM, d)) for d in want)


class Solver:
    """Time stepping for one model (one or many worlds).

    Args:
        model, state: from `warpdfc.engine.model.build`.
        extent: size (m) of the region the particles occupy, per axis, to size the grid.
        use_graph: capture the step in a graph (CUDA graph, or Warp's CPU graph).
        min_neighbours: give every neighbour list room for at least this many.
        walls_in_pair: evaluate the wall contacts inside the pair kernel (None: on the CPU, where
            a particle's data are then read once, in order) or in a kernel of their own (CUDA).
        compact_walls: run that wall kernel over a list of the near-wall particles made at each
            list build (None: whenever it runs) rather than over all particles. On an H100 this
            and `series_log` made the 1M-particle bench step 30 % faster (docs/performance.md).
        series_log: the contact strains ``ln(L / L0)`` by a series (None: on the CPU, where it
            spares a library call in the contact loop) or by ``wp.log`` (CUDA, fast math).
        pair_block_dim: threads per block of the pair kernel.
        pair_max_registers: a cap on the pair kernel's registers per CUDA thread (None: none).
        pair_prefetch: the pair kernel loads the next neighbour's centre and radius before it
            evaluates the current contact (`pair_kernel`'s `prefetch`). None: off. On an H200
            it made the 64-world print sweep's steps 3 % faster but the dense-bed bench 13 %
            (1e5 particles) to 36 % (1e6) slower (docs/performance.md, session 6).
        shifted_worlds: with several worlds, build the neighbour grid with each world shifted by
            whole cells (`world_shifts`) and no groups, rather than as Warp's grouped grid (None:
            shifted). Worlds of a sweep occupy the same region, so in a grouped grid a cell holds
            the points of every world and each query pays two binary searches a cell to find its
            own; shifted, a cell holds mostly one world's points. Lists are the same either way.
        overlap_flag_reads: read the rebuild flag of a chunk while the next chunk runs, so that
            the device never waits for the host between chunks (the flag read cost 8 % of a
            step on an H100, alone as batched). The chunk is then half as long, so that a
            request still gets its build within the same number of steps (`window`) and every
            speed limit holds as before. Results equal the default's (lists are complete either
            way and summed in index order). None: on CUDA (the 64-world print sweep on an H100:
            a case alone 5.4 % faster, docs/performance.md), off on the CPU, where the copy is
            synchronous anyway.
    """

    def __init__(self, model: Model, state: State, *, extent, use_graph: bool = True, min_neighbours: int = 0,
                 walls_in_pair: bool | None = None, compact_walls: bool | None = None,
                 series_log: bool | None = None, pair_block_dim: int = 256, overlap_flag_reads: bool | None = None,
                 shifted_worlds: bool | None = None, pair_max_registers: int | None = None,
                 pair_prefetch: bool | None = None):
        self.model, self.state = model, state
        f = model.features
        self.device = model.device
        cuda = wp.get_device(self.device).is_cuda
        small_skin = not cuda and model.n_particles >= CPU_SMALL_SKIN_PARTICLES
        #: steps from a rebuild request to the build, at most; the skin and limits assume it
        self.window = CPU_CHUNK if small_skin else CHUNK
        self.overlap_flag_reads = cuda if overlap_flag_reads is None else bool(overlap_flag_reads)
        self.chunk = max(1, self.window // 2) if self.overlap_flag_reads else self.window
        self._pending_flags: list = []  # (host copy, event) of flags not read yet, oldest first
        # at most two copies are pending (the chunk in flight and the one before), so two host
        # buffers (pinned on CUDA) and events, used in turn, serve every chunk
        self._flag_buffers = [
            (wp.empty(1, dtype=wp.int32, device="cpu", pinned=cuda), wp.Event(self.device) if cuda else None)
            for _ in range(2)] if self.overlap_flag_reads else []
        self._flag_copies = 0
        self.skin = (CPU_SKIN_FRACTION if small_skin else SKIN_FRACTION) * 2.0 * model.max_outer_radius
        self.cell = 2.0 * model.max_outer_radius + self.skin
        #: several worlds in one grid: shifted apart by whole cells (else Warp's grouped grid)
        self.shifted_worlds = f.grouped and (shifted_worlds is None or bool(shifted_worlds))
        extent = np.asarray(extent, float)
        if self.shifted_worlds:  # room for every world's region, within the cell budget
            extent = extent * model.n_worlds ** (1.0 / 3.0)
        dims = grid_dims(extent, self.cell, model.n_particles)
        self.grid = wp.HashGrid(*dims, device=self.device, dtype=wp.float64)
        grouped = f.grouped and not self.shifted_worlds
        self.grid.reserve(model.n_particles, with_groups=grouped)
        dev = self.device
        self._world_shift = wp.array(world_shifts(model.n_worlds, dims, self.cell) if self.shifted_worlds
                                     else np.zeros((1, 3)), dtype=wp.vec3d, device=dev)
        self._grid_x = wp.empty(model.n_particles if self.shifted_worlds else 0, dtype=wp.vec3d, device=dev)
        # each pair once (with atomics) on the CPU, where threads run in turn; a gather on GPUs
        self.half_list = not cuda
        self._neighbours = neighbour_kernel(grouped=grouped, insertion=f.insertion, half=self.half_list,
                                            shifted=self.shifted_worlds)
        # on the CPU the pair kernel also evaluates the walls (one pass over the particles)
        walls_in_pair = f.walls and (self.half_list if walls_in_pair is None else walls_in_pair)
        series_log = not cuda if series_log is None else series_log
        self._pair_block = int(pair_block_dim)
        prefetch = bool(pair_prefetch)  # None: off (it slows dense beds far more than it speeds prints)
        self._pair = pair_kernel(
            history=f.history, spin=f.spin, insertion=f.insertion, track_energy=f.energy, half=self.half_list,
            implicit=f.implicit_viscous, all_contacts=f.all_contacts, build_up=f.build_up, rolling=f.rolling,
            thixotropy=f.thixotropy, walls=walls_in_pair, box_faces=f.box_faces, rest_strain=f.rest_strain,
            series_log=series_log, max_registers=pair_max_registers, prefetch=prefetch,
        )
        # on CUDA the wall kernel runs over a list of the near-wall particles made at each build
        compact = f.walls and not walls_in_pair and (compact_walls is None or compact_walls)
        self._wall = (
            wall_kernel(history=f.history, spin=f.spin, insertion=f.insertion, track_energy=f.energy,
                        box_faces=f.box_faces, implicit=f.implicit_viscous, build_up=f.build_up, rolling=f.rolling,
                        thixotropy=f.thixotropy, rest_strain=f.rest_strain, compact=compact, series_log=series_log)
            if f.walls and not walls_in_pair
            else None
        )
        self._cull = wall_cull_kernel(box_faces=f.box_faces, insertion=f.insertion, compact=compact) if f.walls else None
        self._near_list = wp.zeros(model.n_particles if compact else 1, dtype=wp.int32, device=dev)
        self._near_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self._integrate = integrate_kernel(spin=f.spin, orientation=f.orientation, insertion=f.insertion,
                                           verlet=f.verlet, implicit=f.implicit_viscous)
        self._kick = verlet_kick_kernel(spin=f.spin, insertion=f.insertion) if f.verlet else None
        # compile (or load from the cache) every kernel of the step now, in parallel, so that a
        # run's wall time does not include it
        kernels = [self._neighbours, self._pair, self._wall, self._cull, self._integrate, self._kick,
                   shift_positions_kernel if self.shifted_worlds else None]
        if f.thixotropy:
            kernels.append(structure_mean_kernel)
        wp.force_load(device=self.device, modules=[k.module for k in kernels if k is not None])
        # Graphs pay on both devices: on the CPU a replay skips the Python launch overhead
        # (about 3x faster for small scenes).
        self.use_graph = use_graph
        self._graphs: dict = {}
        self._warm = False
        self._rebuild_now = False

        self.rebuilds = 0
        self._steps_since_build = 0
        self._wall_margin = 0.0
        self._fastest_wall = 0.0  # m/s, at the last build (wall motion changes request a build)
        self.min_neighbours = int(min_neighbours)
        self.version = 0  # bumped whenever the device state changes: host copies are then stale
        self._clock_at, self._clock_value = None, (0, 0.0)
        self._fit_neighbour_list()
        if self._kick is not None:
            self._forces()  # velocity Verlet starts from the forces of the initial state

    # -- neighbour list -------------------------------------------------------------------
    def _build_neighbours(self) -> None:
        m, s = self.model, self.state
        if self.shifted_worlds:
            wp.launch(shift_positions_kernel, dim=m.n_particles, inputs=[s.x, m.world, self._world_shift],
                      outputs=[self._grid_x], device=self.device)
            self.grid.build(self._grid_x, self.cell)
        else:
            self.grid.build(s.x, self.cell, groups=m.world if m.features.grouped else None)
        wp.launch(
            self._neighbours,
            dim=m.n_particles,
            inputs=[self.grid.id, m.outer_radius, m.world, m.max_outer_radius, self.skin, s.x, s.active,
                    self._world_shift],
            outputs=[s.neighbours, s.neighbour_count, s.x_ref, s.neighbour_overflow],
            device=self.device,
        )
        if self._cull is not None:
            self._fastest_wall = self._wall_speed()
            self._wall_margin = self._moving_wall_margin()
            self._near_count.zero_()
            wp.launch(
                self._cull,
                dim=m.n_particles,
                inputs=[m.walls, m.walls_per_world, m.outer_radius, m.world, self.skin, self._wall_margin, s.time,
                        s.x, s.active],
                outputs=[s.wall_near, self._near_list, self._near_count],
                device=self.device,
            )
        s.rebuild.zero_()
        self.rebuilds += 1
        self._steps_since_build = 0

    def _wall_speed(self) -> float:
        """The fastest wall's speed over all worlds, m/s, from the host copy of the wall rows
        (float32 velocities, as the kernels move the walls; one NumPy reduction: a loop over the
        specs of 64 worlds cost 0.2 ms at every list build)."""
        v = self.model.wall_rows["velocity"].astype(np.float64)
        return float(np.sqrt(np.max(np.sum(v * v, axis=1)))) if len(v) else 0.0

    def _moving_wall_margin(self) -> float:
        """The extra reach (m) at which moving walls are kept in the near-wall masks; 0 (keep
        every moving wall's contacts) when a wall would cover half of it within the `window` of
        steps a rebuild may take."""
        margin = WALL_MARGIN_SKINS * self.skin
        if self._fastest_wall * self.window * self.model.dt > 0.5 * margin:
            return 0.0
        return margin

    def _walls_outran_masks(self) -> bool:
        """A moving wall has covered half its margin since the last build (so a rebuild now
        comes before it covers the whole margin, at most one chunk later)."""
        if self._wall_margin <= 0.0:
            return False
        return self._fastest_wall * self._steps_since_build * self.model.dt > 0.5 * self._wall_margin

    def _fit_neighbour_list(self) -> None:
        """Build the list once and give it room for twice the densest neighbourhood found, so
        that later compaction fits; a later overflow stops the case (see `check`)."""
        s = self.state
        self._build_neighbours()
        need = max(int(s.neighbour_overflow.numpy().max()), int(s.neighbour_count.numpy().max(initial=0)))
        capacity = max(16, 2 * need, self.min_neighbours)
        if capacity != s.neighbours.shape[0]:
            s.neighbours = slot_table(capacity, self.model.n_particles, wp.int32, self.device)
            s.neighbour_overflow.zero_()
            self._build_neighbours()
        if self.model.history_follows_list and s.hist_id.shape[0] != capacity:
            resize_history(self.model, s, capacity)  # every neighbour may become a contact

    def request_rebuild(self) -> None:
        """Ask for a list rebuild before the next step (after particles were inserted or moved
        by the host, or walls changed their motion)."""
        self._rebuild_now = True

    def list_went_stale(self, world: int = 0) -> bool:
        """True if a particle of `world` moved more than half the skin before a list rebuild."""
        return bool(self.state.stale.numpy()[world])

    def neighbour_overflow(self, world: int = 0) -> int:
        """The largest neighbour count of `world` that did not fit the list (0: none)."""
        return int(self.state.neighbour_overflow.numpy()[world])

    # -- one step -------------------------------------------------------------------------
    def compute_forces(self) -> None:
        """Contact forces and moments of the current state into ``state.force``/``torque``
        (neighbour list refreshed first; no integration). For tests and diagnostics."""
        self._build_neighbours()
        self._forces()
        self.version += 1

    def _step_kernels(self) -> None:
        if self._kick is None:  # symplectic Euler: forces at t, then v(t+dt), x(t+dt)
            self._forces()
            self._integrate_step()
            return
        # velocity Verlet: the forces of the step before are in state.force (computed once
        # at the start for the first step)
        self._integrate_step()
        self._forces()
        m, s = self.model, self.state
        wp.launch(
            self._kick,
            dim=m.n_particles,
            inputs=[m.inv_mass, m.inv_inertia, m.world, m.gravity, m.dt, s.force, s.torque, s.active, s.v_half,
                    s.w_half],
            outputs=[s.v, s.w],
            device=self.device,
        )

    def _forces(self) -> None:
        m, s = self.model, self.state
        n = m.n_particles
        if self.half_list:
            s.force.zero_()
            if m.features.spin:
                s.torque.zero_()
            if m.features.implicit_viscous:
                s.damping.zero_()
                if m.features.spin:
                    s.damping_rot.zero_()
        if m.features.thixotropy:
            wp.launch(structure_mean_kernel, dim=n, inputs=[s.structure_sum, s.structure_count],
                      outputs=[s.structure_mean], device=self.device)
        wp.launch(
            self._pair,
            dim=n,
            block_dim=self._pair_block,
            inputs=[
                m.outer_radius, m.aggregate_radius, m.mortar_thickness, m.inertia, m.world, m.materials,
                m.materials_per_world, m.dt, s.neighbours, s.neighbour_count,
                s.x, s.v, s.w, s.active, s.step,
                s.hist_id, s.hist_eps, s.hist_stamp, s.hist_rest, s.hist_strain, s.hist_roll, s.hist_lambda,
                s.structure_mean, s.energy,
            ],
            outputs=[s.force, s.torque, s.overflow, s.damping, s.damping_rot, s.structure_sum, s.structure_count,
                     m.walls, m.walls_per_world, s.time, s.wall_hist, s.wall_rest, s.wall_strain, s.wall_roll,
                     s.wall_lambda, s.wall_near],
            device=self.device,
        )
        if self._wall is not None:
            wp.launch(
                self._wall,
                dim=n,
                inputs=[
                    m.walls, m.walls_per_world, m.aggregate_radius, m.mortar_thickness, m.inertia, m.world,
                    m.materials, m.materials_per_world, m.dt, s.time, s.x, s.v, s.w, s.active, s.wall_hist,
                    s.wall_rest, s.wall_strain, s.step, s.wall_roll, s.wall_lambda, s.structure_mean, s.energy,
                    s.wall_near, self._near_list, self._near_count,
                ],
                outputs=[s.force, s.torque, s.damping, s.damping_rot, s.structure_sum, s.structure_count],
                device=self.device,
            )

    def _integrate_step(self) -> None:
        m, s = self.model, self.state
        wp.launch(
            self._integrate,
            dim=m.n_particles,
            inputs=[m.inv_mass, m.inv_inertia, m.world, m.gravity, m.dt, s.force, s.torque, s.active],
            outputs=[s.x, s.v, s.w, s.q, s.step, s.time, s.x_ref, (0.25 * self.skin) ** 2, (0.5 * self.skin) ** 2,
                     (LOOK_AHEAD_CHUNKS * self.window * m.dt) ** 2,
                     s.rebuild, s.stale, s.v_half, s.w_half, m.mass, m.inertia, s.damping, s.damping_rot],
            device=self.device,
        )

    def advance(self, n_steps: int, *, while_busy: Callable | None = None) -> None:
        """Take `n_steps` steps: graph replays of `chunk` steps, the neighbour list rebuilt
        between chunks when a particle asked for it (one small device-to-host read a chunk).

        `while_busy`: called after each chunk is launched as ``while_busy(busy)``, where
        ``busy()`` says whether the device still runs the chunks before it (the latest chunk,
        if it is the only one not read), so that the host can do other work meanwhile
        (`warpdfc.run.deferred`); only with `overlap_flag_reads` on CUDA, where launches do not
        wait for the device."""
        self.version += 1
        first = True
        while n_steps > 0:
            if self._rebuild_now or self._walls_outran_masks() or self._flag_raised(every=first):
                self._build_neighbours()
                self._rebuild_now = False
                self._pending_flags.clear()  # raised before this build: answered by it
            first = False
            k = min(n_steps, self.chunk)
            self._replay(k)
            self._steps_since_build += k
            n_steps -= k
            if self.overlap_flag_reads:
                self._pending_flags.append(self._copy_flag())
                if while_busy is not None and self._pending_flags[-1][1] is not None:
                    while_busy(self._earlier_chunks_running)

    def _earlier_chunks_running(self) -> bool:
        pending = self._pending_flags
        event = pending[-2][1] if len(pending) > 1 else pending[-1][1]
        return not event.is_complete

    def busy(self) -> bool:
        """Whether the device still runs steps launched by `advance` (False where that cannot
        be known without waiting: on the CPU, or without `overlap_flag_reads`)."""
        pending = self._pending_flags
        return bool(pending) and pending[-1][1] is not None and not pending[-1][1].is_complete

    def _flag_raised(self, every: bool) -> bool:
        """Whether a particle asked for a rebuild: the flag read now, or with
        `overlap_flag_reads` the flag after the chunk before the one in flight (its copy is
        waited for while that one runs), or with `every` (the start of an `advance`, where the
        host has usually synchronised already) every copy not read yet."""
        if not self.overlap_flag_reads:
            return bool(self.state.rebuild.numpy()[0])
        ready = self._pending_flags if every else self._pending_flags[:-1]
        raised = False
        for host, event in ready:
            if event is not None:
                wp.synchronize_event(event)
            raised = raised or bool(host.numpy()[0])
        del self._pending_flags[:len(ready)]
        return raised

    def _copy_flag(self):
        """A copy of the rebuild flag as it stands after the chunks launched so far: on CUDA
        into pinned host memory, asynchronously, with an event to wait for."""
        host, event = self._flag_buffers[self._flag_copies % 2]
        self._flag_copies += 1
        wp.copy(host, self.state.rebuild)
        if event is not None:
            wp.record_event(event)
        return host, event

    def _replay(self, k: int) -> None:
        if not self.use_graph:
            for _ in range(k):
                self._step_kernels()
            return
        if k not in self._graphs:
            if not self._warm:  # compile modules and size buffers outside any capture
                self._step_kernels()
                self._warm = True
                k -= 1
                if k == 0:
                    return
            with wp.ScopedCapture(device=self.device) as capture:
                for _ in range(k):
                    self._step_kernels()
            self._graphs[k] = capture.graph  # capturing does not execute the steps
        wp.capture_launch(self._graphs[k])

    def invalidate_graph(self) -> None:
        """Drop the captured graphs (after arrays were replaced, not merely written)."""
        self._graphs = {}

    # -- host views -----------------------------------------------------------------------
    def _clock(self) -> tuple[int, float]:
        """(steps, time) from the device, read once per `version`."""
        if self._clock_at != self.version:
            self._clock_value = (int(self.state.step.numpy()[0]), float(self.state.time.numpy()[0]))
            self._clock_at = self.version
        return self._clock_value

    @property
    def steps(self) -> int:
        return self._clock()[0]

    @property
    def time(self) -> float:
        return self._clock()[1]

    def history_overflow(self, world: int = 0) -> int:
        """Hard contacts of `world` that found no free history slot (0: none)."""
        return int(self.state.overflow.numpy()[world])
