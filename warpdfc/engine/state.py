"""`State` (the time-varying arrays of a model) and the contact history it holds, as Warp structs:
`ContactHistory` (what each contact slot remembers, one table per quantity), `PairHistory` (the
slots of particle pairs: that memory plus the slot's neighbour and stamp) and `WallHistory` (the
slots of particle-wall contacts), and `ContactMemory`, the same quantities for one contact, as the
kernels carry them (`warpdfc.engine.contact`). docs/contact-state.md tells how to add a quantity.

Every table is a struct of arrays indexed ``[slot, particle]`` (`slot_table`); a quantity no
material of the run uses is an empty array, so a kernel compiled without it reads nothing.
"""
from __future__ import annotations

from dataclasses import dataclass

import warp as wp


@wp.struct
class ContactHistory:
    """What the contact in each slot remembers from its last step: one table per quantity, (K, N)
    for K slots per particle, empty where no material of the run uses the quantity.

    Attributes:
        tangential_strain: stored tangential strain, 1 (float64: steps below float32 resolution)            (K, N) vec3d
        rest_since: step from which the contact has been at rest; wall slots: plus 1, 0 no contact          (K, N) int32
        flow_strain: strain flowed since the time at rest last restarted, 1 (critical flow strain)        (K, N) float64
        rolling_spring: rolling-resistance spring moment on the owning particle, N m                        (K, N) vec3d
        structure: thixotropic structural parameter lambda, 1; wall slots: -1 no contact                  (K, N) float64
        bridge_strain: tangential strain of the yield bridge, 1 (float64, like tangential_strain)          (K, N) vec3d
    """

    tangential_strain: wp.array2d(dtype=wp.vec3d)
    rest_since: wp.array2d(dtype=wp.int32)
    flow_strain: wp.array2d(dtype=wp.float64)
    rolling_spring: wp.array2d(dtype=wp.vec3d)
    structure: wp.array2d(dtype=wp.float64)
    bridge_strain: wp.array2d(dtype=wp.vec3d)


#: The tables of `ContactHistory`: field -> (dtype, fill of a pair slot, fill of a wall slot,
#: the `Features` flag that needs it). A wall slot's fill is its no-contact value.
CONTACT_TABLES = {
    "tangential_strain": (wp.vec3d, wp.vec3d(0.0), wp.vec3d(0.0), "history"),
    "rest_since": (wp.int32, 0, 0, "build_up"),
    "flow_strain": (wp.float64, 0.0, 0.0, "rest_strain"),
    "rolling_spring": (wp.vec3d, wp.vec3d(0.0), wp.vec3d(0.0), "rolling"),
    "structure": (wp.float64, 0.0, -1.0, "thixotropy"),
    "bridge_strain": (wp.vec3d, wp.vec3d(0.0), wp.vec3d(0.0), "yield_bridge"),
}


@wp.struct
class ContactMemory:
    """What one contact carries from step to step: the fields of `ContactHistory` for one slot,
    as the kernels use them (a wall slot's offset and no-contact values undone), 0 where unused.

    Attributes:
        tangential_strain: stored tangential strain, 1                                                             vec3d
        rest_since: step from which the contact has been at rest                                                   int32
        flow_strain: strain flowed since the time at rest last restarted, 1                                      float64
        rolling_spring: rolling-resistance spring moment on the owning particle, N m                               vec3d
        structure: thixotropic structural parameter lambda, 1                                                    float64
        bridge_strain: tangential strain of the yield bridge, 1                                                    vec3d
    """

    tangential_strain: wp.vec3d
    rest_since: wp.int32
    flow_strain: wp.float64
    rolling_spring: wp.vec3d
    structure: wp.float64
    bridge_strain: wp.vec3d


@wp.struct
class PairHistory:
    """The contact slots of particle pairs: K slots per particle, owned by its thread. A slot
    not used at the step before is free.

    Attributes:
        neighbour: index of the slot's neighbour, -1 before first use                                       (K, N) int32
        stamp: step at which the slot was last used, `NEVER_USED` before first use                          (K, N) int32
        memory: what the slot's contact remembers                                                       `ContactHistory`
    """

    neighbour: wp.array2d(dtype=wp.int32)
    stamp: wp.array2d(dtype=wp.int32)
    memory: ContactHistory


#: The contact slots of particle-wall contacts: a fixed slot per wall contact (``Wall.slot``
#: plus the face), (wall_slots, N); a contact that ends is reset to the no-contact values.
WallHistory = ContactHistory

#: A pair slot's stamp before first use: older than any previous step.
NEVER_USED = -1000


def _empty(dtype, device, ndim=1):
    return wp.zeros((0,) * ndim, dtype=dtype, device=device)


def slot_table(slots: int, n: int, dtype, device, fill=0) -> wp.array:
    """A per-particle table of `slots` entries (neighbour list, history slots), shape
    ``(slots, n)`` and indexed ``[slot, particle]`` by the kernels. On CUDA it is slot-major, so
    that neighbouring threads read neighbouring addresses; on the CPU, where one thread walks
    the slots of its particle, it is a transposed view of an ``(n, slots)`` array, so that a
    particle's slots share cache lines instead of lying ``n`` entries apart."""
    if wp.get_device(device).is_cuda:
        return wp.full((slots, n), fill, dtype=dtype, device=device)
    return wp.full((n, slots), fill, dtype=dtype, device=device).transpose()


def _contact_history(features, slots: int, n: int, device, *, used: bool, wall: bool) -> ContactHistory:
    tables = ContactHistory()
    for name, (dtype, pair_fill, wall_fill, flag) in CONTACT_TABLES.items():
        if used and getattr(features, flag):
            setattr(tables, name, slot_table(slots, n, dtype, device, wall_fill if wall else pair_fill))
        else:
            setattr(tables, name, _empty(dtype, device, 2))
    return tables


def pair_history(features, slots: int, n: int, device) -> PairHistory:
    """The pair slots of `n` particles, `slots` each, for `features` (a `Features`; empty tables
    where unused, all empty without history)."""
    history = PairHistory()
    used = features.history
    history.neighbour = slot_table(slots, n, wp.int32, device, -1) if used else _empty(wp.int32, device, 2)
    history.stamp = slot_table(slots, n, wp.int32, device, NEVER_USED) if used else _empty(wp.int32, device, 2)
    history.memory = _contact_history(features, slots, n, device, used=used, wall=False)
    return history


def wall_history(features, wall_slots: int, n: int, device) -> WallHistory:
    """The wall slots of `n` particles (`wall_slots`: the sum of the walls' contacts; one row
    when there are none, never read), all empty without walls."""
    return _contact_history(features, max(wall_slots, 1), n, device, used=features.history and features.walls,
                            wall=True)


@dataclass
class State:
    """Time-varying arrays (N particles, K pair-history slots, W worlds).

    Attributes:
        x: centres, m, (N,) vec3d. v: velocity, m/s, (N,) vec3f. w: spin, 1/s, (N,) vec3f
            (empty without spin). q: orientation, (N,) quatf (empty unless tracked).
        force: N, torque: N m, (N,) vec3f; the contact forces of the last step.
        active: 1 for inserted particles, (N,) int32 (empty without insertion).
        pair_history: the pair contacts' slots (`PairHistory`; empty tables without history).
        wall_history: the wall contacts' slots (`WallHistory`; empty tables without walls or
            history).
        structure_mean: per particle, the mean structural parameter of its contacts at the step
            before, 1, (N,) float32 (what a new contact inherits); structure_sum (float32),
            structure_count (int32): this step's sums for it.
        energy: per particle (dissipated, stored elastic, supplied by moving walls), J, vec3d.
        step: (1,) int32 steps taken. time: (1,) float64 simulated time, s.
        overflow: (W,) int32, per world, hard contacts that found no free history slot.
        neighbours: Verlet list, (M, N) int32 (see `slot_table`); neighbour_count: (N,) int32;
            x_ref: positions at the last list build, m, (N,) vec3d; rebuild: (1,) int32 flag,
            rebuild wanted; stale: (W,) int32, 1 where a world's list went stale;
            neighbour_overflow: (W,) int32, per world the largest count that did not fit M (0: none).
        wall_near: per particle, a bit per wall contact it may touch before the next list build,
            (N,) int32 (empty without walls).
        v_half, w_half: mid-step velocity and spin of velocity Verlet (empty otherwise).
        damping, damping_rot: summed linearised viscous resistance per particle, N s/m and
            N m s, (N,) mat33f (empty unless the viscous stresses are implicit).
        virial: per particle, the time integral of its share of the pair contacts' virial
            ``sum (x_i - x_j) (x) f_ij``, J s, (N,) mat33d (empty unless `Features.virial`);
            contact_time: likewise its share of the time integral of the pair-contact count, s,
            (N,) float64 (summed over the particles: twice the contacts' total time).

    The history tables are also offered under their flat names (``hist_id``, ``hist_eps``,
    ``hist_stamp``, ``hist_rest``, ``hist_strain``, ``hist_roll``, ``hist_lambda``, ``hist_bridge``; ``wall_hist``,
    ``wall_rest``, ``wall_strain``, ``wall_roll``, ``wall_lambda``, ``wall_bridge``), for host code
    and tests.
    """

    x: wp.array
    v: wp.array
    w: wp.array
    q: wp.array
    force: wp.array
    torque: wp.array
    active: wp.array
    pair_history: PairHistory
    wall_history: WallHistory
    structure_mean: wp.array
    structure_sum: wp.array
    structure_count: wp.array
    energy: wp.array
    step: wp.array
    time: wp.array
    overflow: wp.array
    neighbours: wp.array
    neighbour_count: wp.array
    x_ref: wp.array
    rebuild: wp.array
    stale: wp.array
    neighbour_overflow: wp.array
    wall_near: wp.array
    v_half: wp.array
    w_half: wp.array
    damping: wp.array
    damping_rot: wp.array
    virial: wp.array
    contact_time: wp.array

    @property
    def hist_id(self) -> wp.array:
        return self.pair_history.neighbour

    @property
    def hist_stamp(self) -> wp.array:
        return self.pair_history.stamp

    @property
    def hist_eps(self) -> wp.array:
        return self.pair_history.memory.tangential_strain

    @property
    def hist_rest(self) -> wp.array:
        return self.pair_history.memory.rest_since

    @property
    def hist_strain(self) -> wp.array:
        return self.pair_history.memory.flow_strain

    @property
    def hist_roll(self) -> wp.array:
        return self.pair_history.memory.rolling_spring

    @property
    def hist_lambda(self) -> wp.array:
        return self.pair_history.memory.structure

    @property
    def hist_bridge(self) -> wp.array:
        return self.pair_history.memory.bridge_strain

    @property
    def wall_hist(self) -> wp.array:
        return self.wall_history.tangential_strain

    @property
    def wall_rest(self) -> wp.array:
        return self.wall_history.rest_since

    @property
    def wall_strain(self) -> wp.array:
        return self.wall_history.flow_strain

    @property
    def wall_roll(self) -> wp.array:
        return self.wall_history.rolling_spring

    @property
    def wall_lambda(self) -> wp.array:
        return self.wall_history.structure

    @property
    def wall_bridge(self) -> wp.array:
        return self.wall_history.bridge_strain


def resize_history(model, state: State, slots: int) -> None:
    """Give every particle of `state` `slots` empty pair-history slots (before the first step;
    `model`: its `Model`)."""
    state.pair_history = pair_history(model.features, slots, model.n_particles, model.device)
