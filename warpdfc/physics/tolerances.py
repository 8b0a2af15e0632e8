"""The engine's numerical tolerances, in one place: the Verlet skin and how often the rebuild
flag is read, the run-time guard's limits. The solver runs at them and the pre-run checks
(`warpdfc.validation.limits`) hold the inputs to them, so both import them from here.

Why these values: docs/performance.md (skin and chunk on the CPU) and docs/stability.md.
"""
from __future__ import annotations

#: Verlet skin as a fraction of the largest outer diameter (but see `CPU_SKIN_FRACTION`). A
#: particle that has moved a quarter of it asks for a rebuild (and one that its speed would take
#: past half of it within `LOOK_AHEAD_CHUNKS` chunks); the list stays exact until one has moved
#: half of it. Larger skins rebuild less often but check more candidates a step.
SKIN_FRACTION = 0.1
#: Steps per graph replay (but see `CPU_CHUNK`); the rebuild flag is read between chunks, so a
#: particle must not cover a quarter skin within one chunk (`list_speed_limit`).
CHUNK = 10
#: How far (in skins) a moving wall may travel between list builds; within it the near-wall
#: masks keep a moving wall's contacts, beyond it the solver rebuilds.
WALL_MARGIN_SKINS = 1.0
#: On the CPU, from `CPU_SMALL_SKIN_PARTICLES` particles on: half the skin and half the chunk.
#: The same speed then covers a quarter skin in a chunk, so the limits and the guard are the
#: same; the step is cheaper on large beds and dearer on small flowing scenes
#: (docs/performance.md, "CPU skin").
CPU_SKIN_FRACTION = 0.05
CPU_CHUNK = 5
CPU_SMALL_SKIN_PARTICLES = 5000
#: A particle asks for a rebuild when its speed would take it past half the skin within this
#: many chunks (besides at a quarter skin), so that the rebuild comes a chunk before the list
#: could go stale (with a small skin and a coarse step the quarter-skin trigger alone did not).
LOOK_AHEAD_CHUNKS = 2.0
#: Steps between run-time guard checks at most (NaN, runaway speed, lost particles).
GUARD_STEPS = 2000
#: Speed (m/s) above which a particle is taken as runaway; far above any printing process.
RUNAWAY_SPEED = 50.0
#: A particle struck by an imposed motion (wall, nozzle, plate) may leave at up to this many
#: times its speed; the pre-run checks hold that speed to the list's and the guard's limits.
REBOUND = 2.0


def list_speed_limit(max_outer_radius: float, dt: float, *, skin_fraction: float = SKIN_FRACTION,
                     chunk: int = CHUNK) -> float:
    """Fastest speed (m/s) the neighbour list follows: a quarter of the skin
    (``skin_fraction * 2 R_max``) within one chunk of `chunk` steps of `dt` seconds."""
    return skin_fraction * 2.0 * max_outer_radius / (4.0 * chunk * dt)


def speed_limited_dt(max_outer_radius: float, imposed_speed: float) -> float:
    """Longest step (s) at which particles driven at `imposed_speed` (m/s, leaving at up to
    `REBOUND` times it) stay within `list_speed_limit`; infinite when nothing is driven."""
    if imposed_speed <= 0.0:
        return float("inf")
    return list_speed_limit(max_outer_radius, 1.0) / (REBOUND * imposed_speed)
#: Deepest aggregate interpenetration, fraction of the smaller radius, that the pre-run limits
#: let a case reach (start overlaps, impacts: `warpdfc.validation.limits`) and the extreme
#: matrix holds runs to; the step bound takes the hard contact's stiffness there.
MAX_INTERPENETRATION = 0.1
