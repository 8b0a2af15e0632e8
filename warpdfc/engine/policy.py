"""How the engine runs on each kind of device: the choices that change its speed, not its
results (beyond float32 round-off where a sum is reordered), as one preset per device kind.

`Solver` starts from the preset of its device (`policy_for`) and takes any choice given to it
as an override (benchmarks' A/B comparisons, and the tests that run CUDA's kernels on the CPU).
The measurements behind each choice are in docs/performance.md, "Engine choices and their
measurements".
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import warp as wp


@dataclass(frozen=True)
class EnginePolicy:
    """The engine's choices for one kind of device.

    Attributes:
        half_list: each pair listed and evaluated once, by its lower index, the reaction added
            to the other with atomics (half the law evaluations); else a pure gather, every pair
            from both sides, no atomics.
        walls_in_pair: the wall contacts evaluated inside the pair kernel, while a particle's
            data are in cache; else in a wall kernel of their own.
        compact_walls: that wall kernel runs over a list of the near-wall particles made at each
            list build, one thread each; else over every particle.
        series_log: contact strains ``ln(L / L0)`` by a series; else by ``wp.log``.
        overlap_flag_reads: the rebuild flag of a chunk is read while the next chunk runs (with
            chunks half as long, so a request is answered within the same number of steps).
        shifted_worlds: several worlds share the neighbour grid shifted apart by whole cells;
            else as Warp's grouped grid.
        small_skin: from `CPU_SMALL_SKIN_PARTICLES` particles on, half the skin and half the
            chunk (`warpdfc.physics.tolerances`).
        pair_block_dim: threads per block of the pair kernel.
        pair_max_registers: a cap on the pair kernel's registers per CUDA thread (None: the
            compiler's choice).
        pair_prefetch: the pair kernel loads the next neighbour's centre and radius before it
            evaluates the current contact.
    """

    half_list: bool
    walls_in_pair: bool
    compact_walls: bool
    series_log: bool
    overlap_flag_reads: bool
    shifted_worlds: bool
    small_skin: bool
    pair_block_dim: int = 256
    pair_max_registers: int | None = None
    pair_prefetch: bool = False


#: The CPU, where one thread walks its particles one after another.
CPU = EnginePolicy(
    half_list=True,  # threads run in turn: the atomics cost little and the sums stay deterministic
    walls_in_pair=True,  # a near-wall particle's data are read once, in order
    compact_walls=True,  # used only where a test runs the wall kernel on the CPU
    series_log=True,  # no library call in the contact loop
    overlap_flag_reads=False,  # the flag copy is synchronous on the CPU anyway
    shifted_worlds=True,  # a grouped grid pays two binary searches a cell for each query
    small_skin=True,  # large beds step cheaper with the small skin; small flowing scenes would not
    pair_prefetch=False,  # off as on CUDA (not measured on the CPU)
)

#: CUDA devices, where a warp runs 32 particles in lockstep.
CUDA = EnginePolicy(
    half_list=False,  # a gather's sums do not depend on thread order, which a GPU's atomics would
    walls_in_pair=False,  # the few near-wall threads of a warp would hold up its other threads
    compact_walls=True,  # the wall kernel's warps then hold near-wall particles only
    series_log=False,  # with fast math wp.log is a hardware approximation, cheaper than the series
    overlap_flag_reads=True,  # the device never waits for the host between chunks
    shifted_worlds=True,  # a sweep's worlds occupy the same region: shifted, a cell holds one world
    small_skin=False,  # not measured on CUDA; 5-step chunks would double a batch's host synchronisations
    pair_prefetch=False,  # it slows the dense beds far more than it speeds the print sweeps
)


def policy_for(device, **choices) -> EnginePolicy:
    """The preset for `device` (`CUDA` or `CPU`) with each of `choices` (fields of
    `EnginePolicy`) that is not None in its place."""
    preset = CUDA if wp.get_device(device).is_cuda else CPU
    return dataclasses.replace(preset, **{k: v for k, v in choices.items() if v is not None})
