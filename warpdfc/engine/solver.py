"""`Solver`: advances a `Model`/`State` pair by whole steps, launching only the kernels that
`Features` asks for: neighbour grid, pair forces, wall forces (when there are walls), integration,
with the device's choices of `warpdfc.engine.policy`.

The step is captured once in a graph and replayed (`wp.ScopedCapture`), on CUDA and on the CPU.
Nothing here looks at the scene kind.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import warp as wp

from warpdfc.engine.contact import ContactFlags
from warpdfc.engine.kernels_contact import (clear_force_sums, eval_pair_forces, eval_structure_mean, eval_wall_forces,
                                            pair_kernel, structure_mean_kernel, wall_kernel)
from warpdfc.engine.kernels_integrate import eval_integration, eval_verlet_kick, integrate_kernel, verlet_kick_kernel
from warpdfc.engine.kernels_neighbours import (eval_neighbour_list, eval_wall_masks, neighbour_kernel,
                                               shift_positions_kernel, wall_cull_kernel)
from warpdfc.engine.model import Model
from warpdfc.engine.periodic import AXIS_BITS, advance_clock_kernel, eval_advance_clock
from warpdfc.engine.policy import policy_for
from warpdfc.engine.state import State, resize_history, slot_table
from warpdfc.physics.tolerances import (CHUNK, CPU_CHUNK, CPU_SKIN_FRACTION, CPU_SMALL_SKIN_PARTICLES,
                                        LOOK_AHEAD_CHUNKS, SKIN_FRACTION, WALL_MARGIN_SKINS)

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

    A step is a short recipe of `eval_*` calls, each beside its kernels (`_step_kernels`):
    pair forces (with the walls on the CPU), wall forces (CUDA), integration; the neighbour list
    and the near-wall masks are rebuilt between chunks of steps when a particle asks for it.

    Args:
        model, state: from `warpdfc.engine.model.build`.
        extent: size (m) of the region the particles occupy, per axis, to size the grid.
        use_graph: capture the step in a graph (CUDA graph, or Warp's CPU graph); a replay skips
            the launch overhead of every kernel.
        min_neighbours: give every neighbour list room for at least this many.
        walls_in_pair, compact_walls, series_log, pair_block_dim, overlap_flag_reads,
        shifted_worlds, pair_max_registers, pair_prefetch: overrides of the device's
            `warpdfc.engine.policy.EnginePolicy` (None: the preset's choice), for A/B runs and
            for tests that run CUDA's kernels on the CPU.
    """

    def __init__(self, model: Model, state: State, *, extent, use_graph: bool = True, min_neighbours: int = 0,
                 walls_in_pair: bool | None = None, compact_walls: bool | None = None,
                 series_log: bool | None = None, pair_block_dim: int | None = None,
                 overlap_flag_reads: bool | None = None, shifted_worlds: bool | None = None,
                 pair_max_registers: int | None = None, pair_prefetch: bool | None = None,
                 half_list: bool | None = None):
        self.model, self.state = model, state
        f = model.features
        self.device = model.device
        self.policy = policy = policy_for(
            self.device, walls_in_pair=walls_in_pair, compact_walls=compact_walls, series_log=series_log,
            pair_block_dim=pair_block_dim, overlap_flag_reads=overlap_flag_reads, shifted_worlds=shifted_worlds,
            pair_max_registers=pair_max_registers, pair_prefetch=pair_prefetch, half_list=half_list)
        cuda = wp.get_device(self.device).is_cuda
        small_skin = policy.small_skin and model.n_particles >= CPU_SMALL_SKIN_PARTICLES
        #: steps from a rebuild request to the build, at most; the skin and limits assume it
        self.window = CPU_CHUNK if small_skin else CHUNK
        self.overlap_flag_reads = policy.overlap_flag_reads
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
        #: with `window`: how far ahead (s) a particle's speed is looked at for a rebuild request
        self._look_ahead = LOOK_AHEAD_CHUNKS * self.window * model.dt
        #: several worlds in one grid: shifted apart by whole cells (else Warp's grouped grid)
        self.shifted_worlds = f.grouped and policy.shifted_worlds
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
        self.half_list = policy.half_list
        self._neighbours = neighbour_kernel(grouped=grouped, insertion=f.insertion, half=self.half_list,
                                            shifted=self.shifted_worlds, periodic=f.periodic,
                                            lees_edwards=f.lees_edwards)
        #: Lees-Edwards: how fast (m/s) the sliding images move past the cell, at most
        self._image_speed = self._check_periodic_boxes() if f.periodic else 0.0
        self._box_drift = 0.0  # m: how far the periodic lengths changed since the last list build
        self._fit_chunk_to_images()
        walls_in_pair = f.walls and policy.walls_in_pair
        contact = ContactFlags.of(f, series_log=policy.series_log)
        self._pair = pair_kernel(contact, half=self.half_list, walls_in_pair=walls_in_pair,
                                 max_registers=policy.pair_max_registers, prefetch=policy.pair_prefetch,
                                 periodic=f.periodic, lees_edwards=f.lees_edwards, virial=f.virial)
        compact = f.walls and not walls_in_pair and policy.compact_walls
        self._wall = wall_kernel(contact, compact=compact) if f.walls and not walls_in_pair else None
        self._cull = (wall_cull_kernel(box_faces=f.box_faces, insertion=f.insertion, compact=compact) if f.walls
                      else None)
        self._near_list = wp.zeros(model.n_particles if compact else 1, dtype=wp.int32, device=dev)
        self._near_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self._integrate = integrate_kernel(spin=f.spin, orientation=f.orientation, insertion=f.insertion,
                                           verlet=f.verlet, implicit=f.implicit_viscous, periodic=f.periodic,
                                           lees_edwards=f.lees_edwards)
        self._kick = verlet_kick_kernel(spin=f.spin, insertion=f.insertion) if f.verlet else None
        # compile (or load from the cache) every kernel of the step now, in parallel, so that a
        # run's wall time does not include it
        kernels = [self._neighbours, self._pair, self._wall, self._cull, self._integrate, self._kick,
                   shift_positions_kernel if self.shifted_worlds else None,
                   advance_clock_kernel if f.periodic else None]
        if f.thixotropy:
            kernels.append(structure_mean_kernel)
        wp.force_load(device=self.device, modules=[k.module for k in kernels if k is not None])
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

    def _check_periodic_boxes(self) -> float:
        """Refuse a periodic box shorter than two grid cells along a periodic axis (then two images
        of a particle could both be within reach, and the minimum image would miss one), and
        return the fastest Lees-Edwards image speed, ``|shear_rate| length_z`` (m/s)."""
        rows = self.model.boxes.numpy()
        for axis, bit in enumerate(AXIS_BITS):
            if self.model.features.periodic & bit:
                shortest = float(np.min(rows["length"][:, axis]))
                if shortest <= 2.0 * self.cell:
                    raise ValueError(f"periodic box length {shortest:g} m along axis {'xyz'[axis]} must exceed two "
                                     f"neighbour cells ({2.0 * self.cell:g} m: 4 outer radii plus twice the skin)")
        if not self.model.features.lees_edwards:
            return 0.0
        return float(np.max(np.abs(rows["shear_rate"]) * rows["length"][:, 2]))

    def _fit_chunk_to_images(self) -> None:
        """Lees-Edwards: chunks short enough that the images slide at most a quarter skin within
        one, so that the check between chunks (`_images_outran_list`) keeps every list fresh."""
        if self._image_speed > 0.0:
            fits = int(0.25 * self.skin / (self._image_speed * self.model.dt))
            self.chunk = max(1, min(self.chunk, fits))

    def boxes_changed(self, length_change: float) -> None:
        """The host changed the periodic boxes by at most `length_change` (m) along an axis and
        moved the particles with them (`warpdfc.engine.periodic.rescale_height`): check the new
        lengths and take the sliding images' new speed (chunks only ever get shorter, so that a
        box that breathes does not capture a graph per length). The list stays: the particles'
        own moves are watched by the integrator as ever, and the images across a face have moved
        by the length's change on top of them, which counts with the sliding images' drift
        (`_images_outran_list`) until the next build."""
        self._image_speed = self._check_periodic_boxes()
        self._fit_chunk_to_images()
        self._box_drift += abs(float(length_change))
        self.version += 1  # the host copies of the positions are stale

    def _images_outran_list(self, steps_ahead: int) -> bool:
        """Lees-Edwards: the sliding images will have moved a quarter of the skin past the cell
        since the last build within the next `steps_ahead` steps (the particles' own motion is
        watched by the integrator; this is the images' shift on top of it)."""
        drift = self._image_speed * (self._steps_since_build + steps_ahead) * self.model.dt + self._box_drift
        return drift > 0.25 * self.skin

    # -- neighbour list -------------------------------------------------------------------
    def _build_neighbours(self) -> None:
        m, s = self.model, self.state
        eval_neighbour_list(self._neighbours, m, s, self.grid, cell=self.cell, skin=self.skin,
                            shifted=self.shifted_worlds, world_shift=self._world_shift, grid_x=self._grid_x)
        if self._cull is not None:
            self._fastest_wall = self._wall_speed()
            self._wall_margin = self._moving_wall_margin()
            eval_wall_masks(self._cull, m, s, skin=self.skin, wall_margin=self._wall_margin,
                            near_list=self._near_list, near_count=self._near_count)
        s.rebuild.zero_()
        self.rebuilds += 1
        self._steps_since_build = 0
        self._box_drift = 0.0

    def _wall_speed(self) -> float:
        """The fastest wall's speed over all worlds, m/s, from the host copy of the wall rows
        (float32 velocities, as the kernels move the walls; one NumPy reduction, not a loop over
        the worlds' specs, which a list build of a large batch would notice)."""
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
        if self.model.history_follows_list and s.pair_history.neighbour.shape[0] != capacity:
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
        """One step's launches: symplectic Euler takes the forces at t, then v(t+dt), x(t+dt);
        velocity Verlet drifts with the forces of the step before (computed once at the start
        for the first step), then takes the new forces and completes the velocities."""
        m, s = self.model, self.state
        if self._kick is None:
            self._forces()
            eval_integration(self._integrate, m, s, skin=self.skin, look_ahead=self._look_ahead)
            if m.features.periodic:
                eval_advance_clock(m, s)
            return
        eval_integration(self._integrate, m, s, skin=self.skin, look_ahead=self._look_ahead)
        if m.features.periodic:
            eval_advance_clock(m, s)
        self._forces()
        eval_verlet_kick(self._kick, m, s)

    def _forces(self) -> None:
        m, s = self.model, self.state
        if self.half_list:
            clear_force_sums(m, s)
        if m.features.thixotropy:
            eval_structure_mean(m, s)
        eval_pair_forces(self._pair, m, s, block_dim=self.policy.pair_block_dim)
        if self._wall is not None:
            eval_wall_forces(self._wall, m, s, near_list=self._near_list, near_count=self._near_count)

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
            k = min(n_steps, self.chunk)
            if (self._rebuild_now or self._walls_outran_masks() or self._flag_raised(every=first)
                    or ((self._image_speed > 0.0 or self._box_drift > 0.0) and self._images_outran_list(k))):
                self._build_neighbours()
                self._rebuild_now = False
                self._pending_flags.clear()  # raised before this build: answered by it
            first = False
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
