"""The contact code that particle pairs and particle-wall contacts share: loading what a contact
remembers (`warpdfc.engine.state.ContactMemory`) from its slot and storing it back, finding a
pair's slot, and the DFC law with structural build-up, thixotropy and rolling resistance applied
to it (`contact_law`). The geometry of each kind of contact (strains, areas, arms) stays with its
kernel (`warpdfc.engine.kernels_contact`).

Everything here is specialised at compile time for a `ContactFlags` value (`wp.static`): a
quantity no material of the run uses is neither read, computed nor stored. `contact_funcs`
makes the functions for one value, once (its result is cached); Warp keys the compiled code by
the flags' values, so two values never share a binary.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import warp as wp

from warpdfc.engine.state import ContactHistory, ContactMemory, PairHistory
from warpdfc.physics.law import (Material, dfc_stress, dfc_stress_bridged, rest_since, rest_since_strained,
                                 rolling_moment, structure_step)


@dataclass(frozen=True)
class ContactFlags:
    """What the contact kernels compile in; each distinct value gives kernels of its own.

    Attributes:
        history: contacts keep a slot (the tangential strain of hard contacts, at least).
        all_contacts: every contact keeps a slot, not only hard ones (static friction, build-up,
            rolling or thixotropy in some material).
        build_up: slots carry the step since which the contact is at rest.
        rest_strain: slots also carry the strain accumulated while flowing (critical flow strain).
        rolling: slots carry the rolling-resistance spring (needs `spin`).
        thixotropy: slots carry the structural parameter; particles sum theirs for the next
            step's mean (`structure_sum`, `structure_count`).
        yield_bridge: slots carry the yield bridge's strain, and the law is `dfc_stress_bridged`.
        spin: moments and spins. insertion: inactive particles are skipped.
        track_energy: per-particle energy bookkeeping.
        implicit: each particle sums the linearised viscous resistance of its contacts.
        box_faces: the most contacts a single wall gives (6 with an inside box, else 1).
        series_log: normal strains ``ln(L / L0)`` by a series rather than ``wp.log``.
    """

    history: bool = False
    all_contacts: bool = False
    build_up: bool = False
    rest_strain: bool = False
    rolling: bool = False
    thixotropy: bool = False
    yield_bridge: bool = False
    spin: bool = False
    insertion: bool = False
    track_energy: bool = False
    implicit: bool = False
    box_faces: int = 1
    series_log: bool = True

    @staticmethod
    def of(features, *, series_log: bool) -> "ContactFlags":
        """The flags of a run's `Features` (`warpdfc.engine.model.Features`)."""
        return ContactFlags(history=features.history, all_contacts=features.all_contacts, build_up=features.build_up,
                            rest_strain=features.rest_strain, rolling=features.rolling,
                            thixotropy=features.thixotropy, yield_bridge=features.yield_bridge,
                            spin=features.spin, insertion=features.insertion,
                            track_energy=features.energy, implicit=features.implicit_viscous,
                            box_faces=features.box_faces, series_log=bool(series_log))


class ContactFuncs(NamedTuple):
    """The shared contact functions for one `ContactFlags` value (see `contact_funcs`)."""

    load_memory: object
    store_memory: object
    new_pair_memory: object
    find_pair_slot: object
    store_pair_contact: object
    load_wall_memory: object
    store_wall_memory: object
    forget_wall_contact: object
    contact_law: object


@functools.cache
def contact_funcs(flags: ContactFlags) -> ContactFuncs:
    """The `ContactFuncs` for `flags`, made once per value."""

    # -- what a contact remembers, slot by slot: one entry per quantity in each of these three

    @wp.func
    def load_memory(tables: ContactHistory, slot: wp.int32, i: wp.int32) -> ContactMemory:
        """The memory stored in `slot` of particle `i`, as stored."""
        memory = ContactMemory()
        if wp.static(flags.history):
            memory.tangential_strain = tables.tangential_strain[slot, i]
        if wp.static(flags.build_up):
            memory.rest_since = tables.rest_since[slot, i]
        if wp.static(flags.rest_strain):
            memory.flow_strain = tables.flow_strain[slot, i]
        if wp.static(flags.rolling):
            memory.rolling_spring = tables.rolling_spring[slot, i]
        if wp.static(flags.thixotropy):
            memory.structure = tables.structure[slot, i]
        if wp.static(flags.yield_bridge):
            memory.bridge_strain = tables.bridge_strain[slot, i]
        return memory

    @wp.func
    def store_memory(tables_out: ContactHistory, slot: wp.int32, i: wp.int32, memory: ContactMemory):
        """Store `memory` in `slot` of particle `i`, as it is."""
        if wp.static(flags.history):
            tables_out.tangential_strain[slot, i] = memory.tangential_strain
        if wp.static(flags.build_up):
            tables_out.rest_since[slot, i] = memory.rest_since
        if wp.static(flags.rest_strain):
            tables_out.flow_strain[slot, i] = memory.flow_strain
        if wp.static(flags.rolling):
            tables_out.rolling_spring[slot, i] = memory.rolling_spring
        if wp.static(flags.thixotropy):
            tables_out.structure[slot, i] = memory.structure
        if wp.static(flags.yield_bridge):
            tables_out.bridge_strain[slot, i] = memory.bridge_strain

    @wp.func
    def forget_wall_contact(tables_out: ContactHistory, slot: wp.int32, i: wp.int32):
        """Reset a wall slot whose contact ended to the no-contact values (the wall fills of
        `warpdfc.engine.state.CONTACT_TABLES`), writing only what differs from them."""
        if wp.static(flags.history):
            if wp.length_sq(tables_out.tangential_strain[slot, i]) != wp.float64(0.0):
                tables_out.tangential_strain[slot, i] = wp.vec3d(0.0)
        if wp.static(flags.build_up):
            if tables_out.rest_since[slot, i] != 0:
                tables_out.rest_since[slot, i] = 0
        if wp.static(flags.rest_strain):
            if tables_out.flow_strain[slot, i] != wp.float64(0.0):
                tables_out.flow_strain[slot, i] = wp.float64(0.0)
        if wp.static(flags.rolling):
            if wp.length_sq(tables_out.rolling_spring[slot, i]) != wp.float64(0.0):
                tables_out.rolling_spring[slot, i] = wp.vec3d(0.0)
        if wp.static(flags.thixotropy):
            if tables_out.structure[slot, i] >= wp.float64(0.0):
                tables_out.structure[slot, i] = wp.float64(-1.0)
        if wp.static(flags.yield_bridge):
            if wp.length_sq(tables_out.bridge_strain[slot, i]) != wp.float64(0.0):
                tables_out.bridge_strain[slot, i] = wp.vec3d(0.0)

    # -- pair contacts: a slot found or claimed among the owner's K slots

    @wp.func
    def new_pair_memory(now: wp.int32, inherited: wp.float64) -> ContactMemory:
        """The memory of a pair contact that has no slot yet: at rest from `now`, not flowed, no
        spring, the structure `inherited` from its particles."""
        memory = ContactMemory()
        memory.rest_since = now
        memory.structure = inherited
        return memory

    @wp.func
    def find_pair_slot(history: PairHistory, i: wp.int32, j: wp.int32, now: wp.int32):
        """(slot, found): the slot of particle `i` that held its contact with `j` at the step
        before, or else the first free one (not used at the step before; -1: none)."""
        free = int(-1)
        for s in range(history.neighbour.shape[0]):
            stamp = history.stamp[s, i]
            if stamp >= now - 1 and history.neighbour[s, i] == j:
                return s, True
            if free < 0 and stamp < now - 1:
                free = s
        return free, False

    @wp.func
    def store_pair_contact(history_out: PairHistory, slot: wp.int32, i: wp.int32, j: wp.int32, now: wp.int32,
                           memory: ContactMemory):
        """Claim `slot` of particle `i` for its contact with `j` at step `now`, with `memory`."""
        history_out.neighbour[slot, i] = j
        history_out.stamp[slot, i] = now
        store_memory(history_out.memory, slot, i, memory)

    # -- wall contacts: a fixed slot per wall contact, reset when the contact ends

    @wp.func
    def load_wall_memory(tables: ContactHistory, slot: wp.int32, i: wp.int32, now: wp.int32,
                         structure_mean_in: wp.array(dtype=wp.float32)) -> ContactMemory:
        """The memory of a wall contact: a new one (nothing stored) is at rest from `now` and
        takes its particle's mean structure of the step before."""
        memory = load_memory(tables, slot, i)
        if wp.static(flags.build_up):
            memory.rest_since = memory.rest_since - 1  # stored plus 1, so that 0 means no contact
            if memory.rest_since < 0:
                memory.rest_since = now
        if wp.static(flags.thixotropy):
            if memory.structure < wp.float64(0.0):
                memory.structure = wp.float64(structure_mean_in[i])
        return memory

    @wp.func
    def store_wall_memory(tables_out: ContactHistory, slot: wp.int32, i: wp.int32, memory: ContactMemory):
        """Store the memory of a wall contact (its `rest_since` plus 1)."""
        stored = memory
        stored.rest_since = memory.rest_since + 1
        store_memory(tables_out, slot, i, stored)

    # -- the law

    @wp.func
    def contact_law(mat: Material, memory: ContactMemory, eps_N: wp.float32, eps_a: wp.float32, e_N: wp.vec3f,
                    de: wp.vec3f, dt: wp.float32, now: wp.int32, area: wp.float32, w_rel: wp.vec3f,
                    rolling_radius: wp.float32, rolling_inertia: wp.float32):
        """The DFC stress of one contact (`dfc_stress`) with what it remembers, and the memory
        it leaves for the next step: tangential strain, time at rest (`rest_since`,
        `rest_since_strained`), structure (`structure_step`) and rolling spring
        (`rolling_moment`, with the relative spin `w_rel` (1/s), rolling radius (m) and inertia
        (kg m^2) of the contact, and its area (m^2) for the normal force).

        With the yield bridge the law is `dfc_stress_bridged` (the viscosity it returns is the
        plastic one) and the memory carries its strain.

        Returns (stress Pa, dissipation density Pa/s, viscosity Pa s, rolling moment on the
        owner N m, rolling damper power W, memory)."""
        build = float(0.0)
        if wp.static(flags.build_up):
            build = mat.A_thix * float(now - memory.rest_since) * dt
        after = memory
        if wp.static(flags.yield_bridge):
            s_tot, eps_T_new, bridge_new, diss, eta, flowing, s_N, gdot = dfc_stress_bridged(
                mat, eps_N, eps_a, e_N, de, memory.tangential_strain, memory.bridge_strain, dt, build,
                float(memory.structure))
            after.bridge_strain = bridge_new
        else:
            s_tot, eps_T_new, diss, eta, flowing, s_N, gdot = dfc_stress(
                mat, eps_N, eps_a, e_N, de, memory.tangential_strain, dt, build, float(memory.structure))
        after.tangential_strain = eps_T_new
        if wp.static(flags.thixotropy):
            if mat.T_floc > 0.0:
                after.structure = structure_step(mat, memory.structure, gdot, dt)
            else:
                after.structure = wp.float64(0.0)
        if wp.static(flags.rest_strain):
            since, flow_strain = rest_since_strained(mat, memory.rest_since, memory.flow_strain, now, flowing, gdot,
                                                     dt)
            after.rest_since = since
            after.flow_strain = flow_strain
        elif wp.static(flags.build_up):
            after.rest_since = rest_since(memory.rest_since, now, flowing)
        M_roll = wp.vec3f(0.0)
        roll_damped = float(0.0)
        if wp.static(flags.rolling):
            M_roll, spring, roll_damped = rolling_moment(mat, memory.rolling_spring, w_rel, e_N, -area * s_N,
                                                         rolling_radius, rolling_inertia, dt)
            after.rolling_spring = spring
        return s_tot, diss, eta, M_roll, roll_damped, after

    return ContactFuncs(load_memory=load_memory, store_memory=store_memory,
                        new_pair_memory=new_pair_memory, find_pair_slot=find_pair_slot,
                        store_pair_contact=store_pair_contact, load_wall_memory=load_wall_memory,
                        store_wall_memory=store_wall_memory, forget_wall_contact=forget_wall_contact,
                        contact_law=contact_law)
