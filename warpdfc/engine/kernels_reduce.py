"""Per-world reductions and host writes on the device, so that the host does a fixed number of
transfers per guard check, snapshot or event, however many worlds a simulation holds.

`world_sums_kernel` runs once over all particles and adds each particle's share into its
world's row of a (W, `COLUMNS`) float64 table (energies, counts, the largest speed);
`world_flags_kernel` copies the per-world flags of the solver (stale list, overflows) into the
same table, which then comes back to the host in one copy. `scatter_kernel` writes host values
into chosen rows of a state array (insertion, parking of a failed world) without sending the
whole array.
"""
from __future__ import annotations

import functools
from typing import Any

import warp as wp

#: Columns of the per-world table (`warpdfc.run.simulation.Simulation.world_table`).
KINETIC = 0  # J, translation and spin, active particles
GRAVITATIONAL = 1  # J, -sum m x.g over the active particles
DISSIPATED = 2  # J, energy bookkeeping (zero without it)
STORED = 3  # J
SUPPLIED = 4  # J
ACTIVE = 5  # number of active particles
NONFINITE = 6  # active particles with a NaN or Inf in x or v
OUTSIDE = 7  # active particles outside the world's bounds
MAX_SPEED = 8  # m/s, largest speed of a finite active particle
STALE = 9  # 1: the world's neighbour list went stale
NEIGHBOUR_OVERFLOW = 10  # largest neighbour count that did not fit the list (0: none)
HISTORY_OVERFLOW = 11  # hard contacts that found no free history slot
COLUMNS = 12


@functools.cache
def world_sums_kernel(*, spin: bool, insertion: bool, energy: bool):
    """The per-particle part of the table (columns KINETIC..MAX_SPEED), summed with atomics in
    float64 (on the CPU threads run in turn, so the sums are deterministic there)."""

    @wp.kernel(module="unique")
    def world_sums(
        # State in:
        x_in: wp.array(dtype=wp.vec3d),
        v_in: wp.array(dtype=wp.vec3f),
        w_in: wp.array(dtype=wp.vec3f),
        active_in: wp.array(dtype=wp.int32),
        # Model: the world of each particle; mass, inertia and gravity as float64 copies
        world: wp.array(dtype=wp.int32),
        mass: wp.array(dtype=wp.float64),
        inertia: wp.array(dtype=wp.float64),
        gravity: wp.array(dtype=wp.vec3d),
        # In: each world's bounds, m
        lo: wp.array(dtype=wp.vec3d),
        hi: wp.array(dtype=wp.vec3d),
        # State in:
        energy_in: wp.array(dtype=wp.vec3d),
        # Scratch:
        table_out: wp.array2d(dtype=wp.float64),
    ):
        i = wp.tid()
        if wp.static(insertion):
            if active_in[i] == 0:
                return
        k = world[i]
        xi = x_in[i]
        vi = wp.vec3d(v_in[i])
        m = mass[i]
        one = wp.float64(1.0)
        wp.atomic_add(table_out, k, ACTIVE, one)
        ek = wp.float64(0.5) * m * wp.dot(vi, vi)
        if wp.static(spin):
            wi = wp.vec3d(w_in[i])
            ek += wp.float64(0.5) * inertia[i] * wp.dot(wi, wi)
        wp.atomic_add(table_out, k, KINETIC, ek)
        wp.atomic_add(table_out, k, GRAVITATIONAL, -m * wp.dot(xi, gravity[k]))
        if wp.static(energy):
            e = energy_in[i]
            wp.atomic_add(table_out, k, DISSIPATED, e[0])
            wp.atomic_add(table_out, k, STORED, e[1])
            wp.atomic_add(table_out, k, SUPPLIED, e[2])
        if not (wp.isfinite(xi) and wp.isfinite(vi)):
            wp.atomic_add(table_out, k, NONFINITE, one)
            return
        wp.atomic_max(table_out, k, MAX_SPEED, wp.length(vi))
        a = lo[k]
        b = hi[k]
        if xi[0] < a[0] or xi[1] < a[1] or xi[2] < a[2] or xi[0] > b[0] or xi[1] > b[1] or xi[2] > b[2]:
            wp.atomic_add(table_out, k, OUTSIDE, one)

    return world_sums


@wp.kernel(module="unique")
def world_flags_kernel(
    # State in:
    stale_in: wp.array(dtype=wp.int32),
    neighbour_overflow_in: wp.array(dtype=wp.int32),
    overflow_in: wp.array(dtype=wp.int32),
    # Scratch:
    table_out: wp.array2d(dtype=wp.float64),
):
    """The solver's per-world flags into columns STALE..HISTORY_OVERFLOW (one thread a world)."""
    k = wp.tid()
    table_out[k, STALE] = wp.float64(stale_in[k])
    table_out[k, NEIGHBOUR_OVERFLOW] = wp.float64(neighbour_overflow_in[k])
    table_out[k, HISTORY_OVERFLOW] = wp.float64(overflow_in[k])


@wp.kernel(module="unique")
def scatter_kernel(
    # In:
    index: wp.array(dtype=wp.int32),
    values: wp.array(dtype=Any),
    # State out:
    dest_out: wp.array(dtype=Any),
):
    """``dest_out[index[i]] = values[i]``."""
    i = wp.tid()
    dest_out[index[i]] = values[i]
