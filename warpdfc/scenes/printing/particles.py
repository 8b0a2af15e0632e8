"""The print's particles: the insertion batches that fill the nozzle bore (ring patterns, their radii
and volumes, `make_batches`) and, for ``deposition: block``, the ready-made layer blocks (`make_blocks`). SI."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.printing.plan import Geometry


#: Seeded jitter of inserted particles, fraction of the pattern spacing.
JITTER = 0.05


#: Length of the material column in the bore below the piston's lowest position, in nozzle
#: diameters (the bore is this plus one batch spacing plus a margin long).
COLUMN_DIAMETERS = 1.0


#: Smallest number of particles a batch pattern must have (else the nozzle is too narrow).
MIN_BATCH = 3


def ring_pattern(rho_max: float, a: float) -> list[np.ndarray]:
    """Centres of a batch as concentric rings filling a disc of radius `rho_max` (outermost
    first, each an (n, 2) array): points of a ring at least `a` apart (chord), each ring rotated
    to stay at least `a` from the rings outside it and about ``a sqrt(3)/2`` inside the previous
    one (as rows of a hexagonal packing), plus a centre point where it fits."""
    rings: list[np.ndarray] = []
    placed = np.zeros((0, 2))
    rho = rho_max
    while rho >= 0.5 * a - 1e-12:
        found = None
        r_try = rho
        while r_try >= 0.5 * a - 1e-12 and found is None:
            n = max(1, int(math.floor(math.pi / math.asin(min(1.0, a / (2.0 * r_try))) + 1e-9)))
            best_d, best = -1.0, None
            for rot in np.linspace(0.0, 2.0 * math.pi / n, 24, endpoint=False):
                ang = rot + 2.0 * math.pi * np.arange(n) / n
                pts = r_try * np.stack([np.cos(ang), np.sin(ang)], 1)
                d = np.inf if len(placed) == 0 else float(np.min(np.linalg.norm(pts[:, None] - placed[None], axis=2)))
                if d > best_d:
                    best_d, best = d, pts
            if best_d >= a * (1 - 1e-9):
                found = best
            else:
                r_try -= 0.05 * a
        if found is None:
            break
        rings.append(found)
        placed = np.concatenate([placed, found])
        rho = r_try - a * math.sqrt(3.0) / 2.0
    if len(placed) == 0 or float(np.min(np.linalg.norm(placed, axis=1))) >= a * (1 - 1e-9):
        rings.append(np.zeros((1, 2)))
    return rings


def batch_patterns(rho_max: float, a: float) -> tuple[list[np.ndarray], float]:
    """The two alternating batch patterns (n, 2) and the batch spacing s_z (m).

    The second pattern is the first turned rigidly about the axis (so its particles keep their
    distances), without the centre point (which cannot be staggered), by the angle that puts
    its particles farthest from those of the first: s_z is then the smallest vertical distance
    at which every particle of one batch is at least `a` from every particle of the next."""
    rings = ring_pattern(rho_max, a)
    A = np.concatenate(rings)
    off_axis = [r for r in rings if not (len(r) == 1 and not r.any())]
    if not off_axis:  # a single centre point: a plain stack
        return [A, A], a
    B0 = np.concatenate(off_axis)
    best_d2, best = -1.0, B0
    for th in np.linspace(0.0, math.pi, 721):
        c, s = math.cos(th), math.sin(th)
        B = B0 @ np.array([[c, s], [-s, c]])
        d2 = float(np.min(np.sum((A[:, None] - B[None]) ** 2, axis=2)))
        if d2 > best_d2:
            best_d2, best = d2, B
    s_z = math.sqrt(max(a * a - best_d2, (0.5 * a) ** 2))
    return [A, best], s_z


@functools.lru_cache(maxsize=64)
def _batch_patterns_cached(rho_max: float, a: float) -> tuple[list[np.ndarray], float]:
    """`batch_patterns`, searched once per geometry: the cases of a sweep that share the nozzle
    and the particle size share it (the search is most of a print scene's set-up)."""
    return batch_patterns(rho_max, a)


@dataclass
class Batches:
    """The particles in insertion order: batch index, in-plane offset from the nozzle axis,
    radii, and the schedule."""

    batch: np.ndarray  # (N,) batch of each particle, prefill batches first
    offset: np.ndarray  # (N, 3) offset from the piston-relative batch plane: (dx, dy, dz)
    r: np.ndarray
    volume: np.ndarray  # V_p per particle, m^3
    n_prefill: int  # batches in the bore at t = 0 (active from the start)
    plane0: float  # height of the lowest prefill batch plane above the substrate, m
    times: np.ndarray  # insertion time of extrusion batch k (k = 0..), s
    speeds: np.ndarray  # piston speed (relative to the nozzle) of cycle c (c = 0 is the prefill cycle), m/s
    cycle_start: np.ndarray  # start time of cycle c, s
    s_z: float
    rho_s: float
    strokes: np.ndarray | None = None  # along a toolpath: piston travel per volume out of cycle c, m/m^3


def make_batches(g: Geometry, cfg: dict, rng: np.random.Generator) -> Batches:
    """All particles of the case, batch by batch, and the insertion schedule.

    A particle carries the volume of concrete of its share of the bore: one batch spacing of
    bore, ``pi D^2 s_z / 4``, over the mean number of particles a batch holds (scaled by
    ``R^3 / <R^3>`` with unequal radii, as the masses are), so that the column leaves the nozzle
    as densely packed as it was inserted and moves at the mean speed ``extrusion_speed``."""
    mat = MaterialParams.from_config(cfg["material"])
    patterns, s_z = _batch_patterns_cached(g.rho_max, g.a)
    patterns = [p.copy() for p in patterns]
    # prefill: the bore full, batches stacked from half a spacing above the tip
    plane0 = g.t + 0.5 * s_z
    n_pre = max(2, int(math.ceil(COLUMN_DIAMETERS * g.D / s_z)))
    mean_n = float(np.mean([len(p) for p in patterns]))
    V_mean = math.pi * g.D * g.D / 4.0 * s_z / mean_n  # volume of concrete per particle
    extruded = g.Q * g.T_ext if g.flow is None else g.flow.total
    n_ext = int(math.ceil(extruded / (V_mean * mean_n) * 1.3)) + 4
    pool_n = int((n_pre + n_ext) * max(len(p) for p in patterns))
    r_pool = mat.aggregate_radius.sample(pool_n, rng)
    R3 = (r_pool + g.h) ** 3
    vol_pool = V_mean * R3 / np.mean(R3)
    rho_s = mat.density * V_mean / ((4.0 / 3.0) * math.pi * float(np.mean(R3)))
    batch, offs, radii, vols = [], [], [], []
    used = 0
    k = 0
    t = 0.0
    times, speeds, starts = [], [], [0.0]
    strokes, carried = [], 0.0  # along a toolpath: piston travel per volume out (m/m3), volume out so far
    while True:
        pat = patterns[k % 2]
        n = len(pat)
        if used + n > pool_n:  # pragma: no cover - the pool has 30 % to spare
            raise RuntimeError("internal: radius pool exhausted")
        vv = vol_pool[used:used + n]
        radii.append(r_pool[used:used + n])
        used += n
        jit = JITTER * g.a * rng.uniform(-1.0, 1.0, (n, 2))
        dz = -JITTER * g.a * rng.uniform(0.0, 1.0, n)
        batch.append(np.full(n, k))
        offs.append(np.column_stack([pat + jit, dz]))
        vols.append(vv)
        Vk = float(vv.sum())
        if k >= n_pre:  # an extrusion batch, inserted at t
            times.append(t)
            starts.append(t)
        if k >= n_pre - 1 and g.flow is None:  # the cycle that follows the top batch of the column
            speeds.append(s_z * g.Q / Vk)
            t += Vk / g.Q
            if t >= g.T_ext:
                break
        elif k >= n_pre - 1:  # along a toolpath the flow varies: batch k goes in when it has carried the ones before
            speeds.append(s_z * g.Q / Vk)
            strokes.append(s_z / Vk)
            carried += Vk
            if carried >= g.flow.total * (1 - 1e-12):
                break
            t = g.flow.time_of_volume(carried)
        k += 1
    return Batches(
        batch=np.concatenate(batch), offset=np.concatenate(offs), r=np.concatenate(radii),
        volume=np.concatenate(vols), n_prefill=n_pre, plane0=plane0, times=np.array(times),
        speeds=np.array(speeds),
        cycle_start=np.array(starts), s_z=s_z, rho_s=rho_s, strokes=np.array(strokes) if g.flow is not None else None,
    )


def block_planes(Lp: float, W: float, t: float, Re: float, a: float, reach: float, k: int = 0) -> list[np.ndarray]:
    """Centres of the ready-made strand block of layer `k` for `deposition: block`, plane by
    plane ((n, 3) arrays; z above the layer's base ``k t``); empty planes when the block is too
    small to hold a row.

    The wall is one packing of triangular planes stacked ABC (as in fcc), plane J at
    ``Re + J dz``, at rest: every pair of particles is either at the zero-stress distance `a`
    or out of reach of each other's mortar (`reach` = ``2 (r + h)``), so that no bridge starts
    in tension or compression. Every layer holds ``n_z`` planes (the wall is ``t`` per layer),
    ``n_z`` the fewest that make ``dz = t / n_z <= sqrt(a^2 - reach^2/3)``; the in-plane spacing
    ``s = sqrt(3 (a^2 - dz^2)) >= reach`` then keeps the neighbours of adjacent planes at `a`
    (``s^2/3 + dz^2 = a^2``) and those within a plane out of reach. Each particle is held by the
    three below and the three above it only: like a disordered paste, and unlike a full fcc
    packing (whose bonds make a rigid truss that stands on its elastic bridges whatever the
    yield stress), the planes must shear to settle, and the yield stress holds them. Every
    plane holds the same ``nx`` by ``ny`` points (rows along x), the most whose effective
    spheres (radius `Re`) lie within ``[0, Lp] x [-W/2, W/2]`` for all three stacking positions,
    centred."""
    dz_max = math.sqrt(max(a * a - reach * reach / 3.0, 0.0))
    nz = max(1, int(math.ceil(t / dz_max - 1e-9))) if dz_max > 0 else 1
    dz = t / nz
    s = math.sqrt(3.0 * (a * a - dz * dz)) if dz < a else reach
    row = s * math.sqrt(3.0) / 2.0
    # the three stacking positions, the x shift taken modulo s (a lattice translation)
    shifts = np.array([[(0.5 * q * s) % s, q * s / (2.0 * math.sqrt(3.0))] for q in range(3)])
    span_x, span_y = Lp - 2.0 * Re - 0.5 * s - np.ptp(shifts[:, 0]), W - 2.0 * Re - np.ptp(shifts[:, 1])
    nx = int(math.floor(span_x / s + 1e-9)) + 1 if span_x >= 0 else 0
    ny = int(math.floor(span_y / row + 1e-9)) + 1 if span_y >= 0 else 0
    x0 = 0.5 * (Lp - (nx - 1) * s - 0.5 * s) - 0.5 * (shifts[:, 0].min() + shifts[:, 0].max())
    y0 = -0.5 * (ny - 1) * row - 0.5 * (shifts[:, 1].min() + shifts[:, 1].max())
    i, m = (q.ravel() for q in np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"))
    planes = []
    for j in range(nz):
        sx, sy = shifts[(k * nz + j) % 3]
        px = x0 + sx + i * s + (m % 2) * 0.5 * s
        py = y0 + sy + m * row
        planes.append(np.column_stack([px, py, np.full(len(px), Re + j * dz)]))
    return planes


@dataclass
class Blocks:
    """The particles of `deposition: block`, layer by layer: centres relative to the layer's
    base (x along the path, y across, z above the base), radii, volumes represented."""

    x_rel: np.ndarray  # (N, 3), m
    layer: np.ndarray  # (N,) layer of each particle
    r: np.ndarray
    volume: np.ndarray  # V_p per particle, m^3
    rho_s: float
    width: float  # block width A / t, m


def make_blocks(g: Geometry, cfg: dict, rng: np.random.Generator) -> Blocks:
    """One block per layer: the packing of `block_planes`, not jittered (a jittered pair
    would start in tension or compression, and the tensile strength is reached at a strain of
    ``sigma_t / E_Nm``, 0.5 % for the print configs), aggregate radii from
    ``material.aggregate_radius``. A particle stands for its share of the
    strand's volume ``A L_p`` (``A = (pi D^2/4) U/V``, times ``R^3/<R^3>`` with unequal radii),
    and the particle density is rescaled so that a block weighs ``rho_c A L_p``: the stress under
    n layers is ``rho_c g n t``, as in Roussel's criterion."""
    W = g.A_th / g.t
    blocks = [np.concatenate(block_planes(g.Lp, W, g.t, g.Re_max, g.a, 2.0 * (g.r_max + g.h), k))
              for k in range(g.layers)]
    n_b = len(blocks[0])  # every block holds the same number of particles
    mat = MaterialParams.from_config(cfg["material"])
    r = mat.aggregate_radius.sample(n_b * g.layers, rng)
    R3 = (r + g.h) ** 3
    layer = np.repeat(np.arange(g.layers), n_b)
    V_mean = g.A_th * g.Lp / n_b  # the mean volume of concrete a particle stands for
    vol = V_mean * R3 / np.mean(R3)
    rho_s = mat.density * V_mean / ((4.0 / 3.0) * math.pi * float(np.mean(R3)))
    return Blocks(x_rel=np.concatenate(blocks), layer=layer, r=r, volume=vol, rho_s=rho_s, width=W)
