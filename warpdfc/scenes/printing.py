"""Scene ``print``: extrusion of fresh concrete through a moving nozzle, layer upon layer.

All SI; ``docs/scenes-print.md`` has the full description, the reasons and what was measured.

- Substrate: a padded plane whose material surface (core + padding) is z = 0. Its contacts
  have `SUBSTRATE_GRIP` times the mortar's yield stress: a rough bed that the strand grips
  (with the mortar's own, the tension of the extruded material drags the fresh strand along).
- Nozzle: a thin-walled tube (a finite inside cylinder, padded on both faces and round its rim)
  moving with the nozzle; core radius ``D/2 + p`` and rim core one padding above the tip, so
  that the material surfaces in the bore and under the rim are at diameter ``D`` and at the tip
  height. The tip is ``layer_height`` above the substrate surface for layer 1 (k times for
  layer k).
- Piston: a padded plane in the bore (normal -z) pushing the column down at the speed that
  carries the flux (positive displacement, like a ram extruder). At the end of each batch cycle
  it jumps back up one batch spacing and a new batch is inserted under it.
- Path: layer k runs along +x (k even, from x = 0) or -x (k odd, from x = path_length) at
  ``nozzle_speed``; between layers the nozzle rises by ``layer_height`` at ``nozzle_speed``,
  still extruding; after the last pass extrusion stops and the nozzle lifts off by one diameter.

Particles. Batches are concentric rings of particles at the zero-stress distance filling the
bore cross-section (`batch_patterns`), alternate batches rotated so that they nest; aggregate
radii from ``material.aggregate_radius`` (seeded), seeded jitter `JITTER`. At t = 0 the bore is
full (one nozzle diameter of column); later batches are parked far below the substrate until
inserted, with the piston's velocity (nozzle velocity plus the downward column speed).

Volume bookkeeping. A particle stands for the volume of concrete ``V_p = m / rho_c``
(``rho_c = material.density``): its share of the bore, one batch spacing of bore
``pi D^2 s_z / 4`` over the mean number of particles in a batch (times ``R^3 / <R^3>`` for
unequal radii, as the masses are). The particle density is rescaled to
``rho_s = rho_c V_p / (4/3 pi R^3)``, so that the mass of the material is the concrete density
times its volume. Batch k is inserted when the flux ``Q = extrusion_speed pi D^2 / 4`` has
carried the volume of the batches before it (the cycle after batch k lasts ``V_k / Q``), so the
inserted volume follows ``Q t`` within one batch, and the column moves at the mean speed
``extrusion_speed``.

Spin is integrated only with rolling resistance (`spins`): the DFC law alone has none, and a
particle squeezed out of the strand rolls away on the substrate without losing energy;
translations only is the limit of a strong rolling resistance (a mortar-coated aggregate does not
roll on a bed). With ``material.rolling`` the particles spin and the resistance is the one given.

Uses: pair kernel, wall kernel (plane, tube, plane), hard-contact history, insertion; spin only
with rolling resistance.
Metrics: see `NozzlePrint.finish`. Error estimate: the mass-conservation residual
``|V_deposited - Q T| / (Q T)`` at the end of extrusion T (deposited: out of the nozzle).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from warpdfc.config.schema import choice, integer, make_error, num
from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams
from warpdfc.result import Quantity
from warpdfc.scenes.base import Scene, ClearanceQuery, Needs, SceneSetup
from warpdfc.walls.base import WallKind, WallSpec

def spins(cfg: dict) -> bool:
    """Particle spin is integrated: only with rolling resistance (see the module notes)."""
    return MaterialParams.from_config(cfg["material"]).rolling is not None

#: Yield stress of the substrate contacts over the mortar's (a rough bed the strand grips)
SUBSTRATE_GRIP = 10.0

#: Planes that cut the strand at a station (spread over the station's slab) for width and height.
CUTS = 5
#: Seeded jitter of inserted particles, fraction of the pattern spacing.
JITTER = 0.05
#: Length of the material column in the bore below the piston's lowest position, in nozzle
#: diameters (the bore is this plus one batch spacing plus a margin long).
COLUMN_DIAMETERS = 1.0
#: A layer has collapsed where its height falls below this fraction of the layer height ...
COLLAPSE_HEIGHT = 0.5
#: ... or its width exceeds this multiple of the stadium width of the extruded area.
COLLAPSE_WIDTH = 2.0
#: A station is a gap (the strand is torn) when its area is below this fraction of the expected.
TORN_AREA = 0.1
#: A print has failed once the bottom layer has lost more than this fraction of its height since
#: it was laid ...
FAIL_BOTTOM = 0.1
#: ... or the highest layer laid has sunk by more than this many layer heights since it was laid
#: (docs/buildability.md: what standing and failing walls measured).
FAIL_TOP = 0.2
#: Smallest number of particles a batch pattern must have (else the nozzle is too narrow).
MIN_BATCH = 3
#: Wall index of the substrate, the nozzle bore and the piston in `SceneSetup.walls`.
SUBSTRATE, NOZZLE, PISTON = 0, 1, 2


# ----------------------------------------------------------------------------- geometry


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


def _sphere_below(u: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Fraction of the volume of a sphere of radius R lying below a plane at height u above its
    centre (u may be negative)."""
    u = np.clip(u, -R, R)
    return 0.5 + 0.75 * u / R - 0.25 * (u / R) ** 3


def slab_fraction(xc: np.ndarray, R: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Fraction of each sphere (centre coordinate `xc`, radius `R`) between planes lo < hi."""
    return _sphere_below(hi - xc, R) - _sphere_below(lo - xc, R)


@dataclass
class Segment:
    t0: float
    t1: float
    p0: np.ndarray  # nozzle tip centre at t0, m
    vel: np.ndarray  # m/s
    layer: int
    extruding: bool
    kind: str  # pass | rise | lift | rest


@dataclass
class Plan:
    """Nozzle kinematics: a list of constant-velocity segments."""

    segments: list

    def index(self, t: float) -> int:
        for k, s in enumerate(self.segments):
            if t < s.t1:
                return k
        return len(self.segments) - 1

    def at(self, t: float, reach: float = 0.0):
        """Tip position, velocity and segment at time t; a segment that starts within `reach`
        after t counts as begun (events land on whole steps, a hair before or after the
        planned time)."""
        s = self.segments[self.index(t + reach)]
        return s.p0 + s.vel * (t - s.t0), s.vel, s

    @property
    def boundaries(self) -> list[float]:
        return [s.t1 for s in self.segments if math.isfinite(s.t1)]


@dataclass
class Geometry:
    """Everything derived from a print config, m / s / m^3."""

    D: float
    V: float
    U: float
    t: float
    layers: int
    Lp: float
    p_s: float
    p_n: float
    r_min: float
    r_max: float
    h: float
    a: float
    Q: float
    A_th: float
    W_st: float
    stations: np.ndarray
    slab: float
    T_pass: float
    T_rise: float
    T_ext: float
    T_lift: float
    deposition: str = "nozzle"
    T_cycle: float = 0.0
    T_print: float = 0.0

    @property
    def Re_max(self) -> float:
        return self.r_max + 0.5 * self.h

    @property
    def rho_max(self) -> float:
        """Largest radial position of an inserted centre: zero stress with the bore wall."""
        return 0.5 * self.D - self.Re_max


def geometry(cfg: dict) -> Geometry:
    sc, mat = cfg["scene"], MaterialParams.from_config(cfg["material"])
    D, V, U, t = (float(sc[k]) for k in ("nozzle_diameter", "nozzle_speed", "extrusion_speed", "layer_height"))
    layers, Lp = int(sc["layers"]), float(sc["path_length"])
    h = mat.mortar_thickness
    p_s = h if sc.get("substrate_padding") is None else float(sc["substrate_padding"])
    p_n = h if sc.get("nozzle_padding") is None else float(sc["nozzle_padding"])
    r_min, r_max = mat.aggregate_radius.smallest, mat.aggregate_radius.largest
    a = 2.0 * r_max + h  # zero-stress distance of the two largest particles
    Q = U * math.pi * D * D / 4.0
    A_th = Q / V
    W_st = A_th / t + t * (1.0 - math.pi / 4.0)
    # stations: the centres of `stations` equal slabs tiling the steady middle [D, Lp - D]
    n_st = int(sc["stations"])
    slab = (Lp - 2.0 * D) / n_st
    st = D + (np.arange(n_st) + 0.5) * slab
    T_pass = Lp / V
    T_rise = t / V
    deposition = sc.get("deposition", "nozzle")
    # cycle time: from the start of one layer to the start of the next
    T_cycle = T_pass + T_rise if sc.get("cycle_time") is None else float(sc["cycle_time"])
    if deposition == "nozzle":
        T_ext = layers * T_pass + (layers - 1) * T_rise
        T_print = T_ext
    else:  # block k lands at k T_cycle; the last one rests one cycle like the others
        T_ext = (layers - 1) * T_cycle
        T_print = layers * T_cycle
    return Geometry(D=D, V=V, U=U, t=t, layers=layers, Lp=Lp, p_s=p_s, p_n=p_n, r_min=r_min, r_max=r_max,
                    h=h, a=a, Q=Q, A_th=A_th, W_st=W_st, stations=st, slab=slab, T_pass=T_pass,
                    T_rise=T_rise, T_ext=T_ext, T_lift=D / V, deposition=deposition, T_cycle=T_cycle,
                    T_print=T_print)


def plan(g: Geometry) -> Plan:
    segs = []
    t0 = 0.0
    for k in range(g.layers):
        direction = 1.0 if k % 2 == 0 else -1.0
        x0 = 0.0 if direction > 0 else g.Lp
        z = (k + 1) * g.t
        segs.append(Segment(t0, t0 + g.T_pass, np.array([x0, 0.0, z]), np.array([direction * g.V, 0, 0]), k, True, "pass"))
        t0 += g.T_pass
        if k < g.layers - 1:
            x1 = g.Lp if direction > 0 else 0.0
            segs.append(Segment(t0, t0 + g.T_rise, np.array([x1, 0.0, z]), np.array([0, 0, g.V]), k, True, "rise"))
            t0 += g.T_rise
    last = segs[-1]
    p_end = last.p0 + last.vel * (last.t1 - last.t0)
    segs.append(Segment(t0, t0 + g.T_lift, p_end, np.array([0, 0, g.V]), g.layers - 1, False, "lift"))
    segs.append(Segment(t0 + g.T_lift, math.inf, p_end + np.array([0, 0, g.D]), np.zeros(3), g.layers - 1, False, "rest"))
    return Plan(segs)


def _active(sim) -> tuple[np.ndarray, np.ndarray]:
    """(indices, centres (k, 3) m) of the active particles of world `sim`."""
    idx = np.flatnonzero(sim.active_mask())
    return idx, sim.positions()[idx]


def failed(bottom_loss: float, top_drop: float, t: float) -> bool:
    """The failure criterion of a print (docs/buildability.md): the bottom layer has lost more
    than `FAIL_BOTTOM` of the layer height `t`, or the highest layer has sunk by more than
    `FAIL_TOP` layer heights since it was laid (m; NaN: not yet laid)."""
    return bool(bottom_loss > FAIL_BOTTOM * t or top_drop > FAIL_TOP * t)


def roussel_layers(tau0: float, A_thix: float, rho: float, grav: float, t: float, t_c: float) -> float:
    """Roussel's (2018) number of layers at failure of a wall of layers of height `t` laid every
    `t_c` seconds: the bottom layer yields when the weight on it, ``rho g n t``, reaches
    ``sqrt(3) (tau0 + A_thix n t_c)``: ``n_max = sqrt(3) tau0 / (rho g t - sqrt(3) A_thix t_c)``
    (inf where the strength grows faster than the load; NaN for a NaN rate)."""
    if math.isnan(A_thix):
        return float("nan")
    den = rho * grav * t - math.sqrt(3.0) * A_thix * t_c
    return math.sqrt(3.0) * tau0 / den if den > 0 else math.inf


def creep_rate(t: np.ndarray, loss: np.ndarray, window: float) -> float:
    """Least-squares slope (m/s) of `loss` (m) over times `t` (s) within `window` of the last;
    NaN unless two distinct times are in it."""
    if not len(t):
        return float("nan")
    sel = t >= t[-1] - window * (1 - 1e-9)
    tt, yy = t[sel], loss[sel]
    var = float(np.sum((tt - tt.mean()) ** 2))
    if var <= (1e-9 * window) ** 2 * len(tt):
        return float("nan")
    return float(np.sum((tt - tt.mean()) * (yy - yy.mean())) / var)


def linear_build_up(mat: MaterialParams) -> tuple[float, float]:
    """(tau0, A) of a material as Roussel's linear build-up ``tau0 + A t`` of a contact at rest,
    Pa and Pa/s: ``A_thix``, plus with ``thixotropy`` of ``m = 0`` (``lambda = lambda0 + t / T``
    at rest) the yield stress ``tau0 (1 + lambda0)`` and ``A = A_thix + tau0 / T``; (tau0, NaN)
    for ``m > 0``, whose build-up is not linear."""
    tau0, A = mat.tau0, mat.A_thix
    th = mat.thixotropy
    if th is not None:
        if th.m > 0.0:
            return tau0, float("nan")
        A += tau0 / th.T
        tau0 *= 1.0 + th.lambda0
    return tau0, A


# ----------------------------------------------------------------------------- checks


def check(cfg: dict) -> None:
    g = geometry(cfg)
    Re = g.Re_max
    if g.t < 2.0 * Re:
        raise InputError("scene.layer_height", g.t,
                         f"must be >= the effective diameter of the largest particle 2 (r + h/2) = {2 * Re:.4g} m "
                         "(a layer is at least one particle thick)")
    sc = cfg["scene"]
    if g.deposition == "nozzle":
        if sc.get("cycle_time") is not None:
            raise InputError("scene.cycle_time", sc["cycle_time"],
                             "must be null with scene.deposition: nozzle (a nozzle print's cycle time is "
                             "(path_length + layer_height) / nozzle_speed); set a cycle time with "
                             "scene.deposition: block")
        if g.rho_max <= 0 or len(np.concatenate(ring_pattern(g.rho_max, g.a))) < MIN_BATCH:
            raise InputError("scene.nozzle_diameter", g.D,
                             f"must hold at least {MIN_BATCH} particles across (largest effective diameter "
                             f"{2 * Re:.4g} m): use a wider nozzle or smaller particles")
    else:
        width = g.A_th / g.t
        if len(block_planes(g.Lp, width, g.t, Re, g.a, 2.0 * (g.r_max + g.h))[0]) == 0:
            raise InputError("scene.nozzle_diameter", g.D,
                             f"too small for scene.deposition: block: the block of the strand's area "
                             f"(pi D^2/4) U/V over layer_height, {width:.4g} m wide, must hold a row of particles "
                             f"in each plane of its lattice (effective diameter {2 * Re:.4g} m); use a wider "
                             "nozzle, a lower layer or smaller particles")
    if g.Lp <= 2.0 * g.D:
        raise InputError("scene.path_length", g.Lp,
                         f"must be > 2 nozzle diameters = {2 * g.D:.4g} m (stations leave out one diameter "
                         "at each end of a pass)")
    dur = float(cfg["solver"]["duration"])
    if dur < g.T_print * (1 - 1e-9):
        what = ("layers * path_length / nozzle_speed + the rises between layers" if g.deposition == "nozzle"
                else "layers * cycle time: the last block rests one cycle like the others")
        raise InputError("solver.duration", dur, f"must be >= the print time {g.T_print:.6g} s ({what}) for this print")


# ----------------------------------------------------------------------------- build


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
    n_ext = int(math.ceil(g.Q * g.T_ext / (V_mean * mean_n) * 1.3)) + 4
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
        if k >= n_pre - 1:  # the cycle that follows the top batch of the column
            speeds.append(s_z * g.Q / Vk)
            t += Vk / g.Q
            if t >= g.T_ext:
                break
        k += 1
    return Batches(
        batch=np.concatenate(batch), offset=np.concatenate(offs), r=np.concatenate(radii),
        volume=np.concatenate(vols), n_prefill=n_pre, plane0=plane0, times=np.array(times),
        speeds=np.array(speeds),
        cycle_start=np.array(starts), s_z=s_z, rho_s=rho_s,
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


@dataclass
class Section:
    """One layer at one station: area (m^2), width (m), top (m), height (m), particles."""

    area: float
    width: float
    top: float
    height: float
    count: int


def _cluster(lo: np.ndarray, hi: np.ndarray, gap: float) -> np.ndarray:
    """Mask of the largest group of intervals [lo, hi] along a line in which no gap between
    neighbours exceeds `gap` (a stray particle that has rolled away does not widen the strand)."""
    order = np.argsort(lo)
    l, h = lo[order], np.maximum.accumulate(hi[order])
    cut = np.flatnonzero(l[1:] - h[:-1] > gap)
    edges = np.concatenate([[0], cut + 1, [len(l)]])
    k = int(np.argmax(np.diff(edges)))
    keep = np.zeros(len(lo), bool)
    keep[order[edges[k]:edges[k + 1]]] = True
    return keep


def cut(x: np.ndarray, Re: np.ndarray, plane: float, gap: float):
    """Section of the union of effective spheres (centres `x`, radii `Re`) by the plane
    ``x = plane``: (width, top) of its largest group along y, or None where it cuts nothing."""
    d = x[:, 0] - plane
    hit = np.abs(d) < Re
    if not hit.any():
        return None
    rho = np.sqrt(Re[hit] ** 2 - d[hit] ** 2)  # radii of the circles cut
    y, z = x[hit, 1], x[hit, 2]
    keep = _cluster(y - rho, y + rho, gap)
    return float(np.max(y[keep] + rho[keep]) - np.min(y[keep] - rho[keep])), float(np.max(z[keep] + rho[keep]))


def cuts(x: np.ndarray, Re: np.ndarray, planes: np.ndarray, gap: float, group: np.ndarray | None = None,
         n_groups: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """`cut` by each of `planes` at once, in a few array operations (the same values): (width,
    top) arrays, NaN where a plane cuts nothing. With `group` (each particle's group, 0 to
    ``n_groups - 1``) the particles of each group are cut apart: arrays (n_groups, len(planes))."""
    P = len(planes)
    d = x[:, 0, None] - planes[None, :]
    i, p = np.nonzero(np.abs(d) < Re[:, None])
    rho = np.sqrt(Re[i] ** 2 - d[i, p] ** 2)
    q = p if group is None else group[i] * P + p  # the section each circle belongs to
    y = x[i, 1]
    lo, hi, zt = y - rho, y + rho, x[i, 2] + rho
    n_q = n_groups * P
    width, top = np.full(n_q, np.nan), np.full(n_q, np.nan)
    if len(q):
        # `_cluster` in every section: the circles by section and lower edge, the running upper
        # edge within a section (a padded row each), and a group starts at a section's first
        # circle or after a gap wider than `gap` (the order of equal lower edges changes none)
        o = np.lexsort((lo, q))
        q, lo, hi, zt = q[o], lo[o], hi[o], zt[o]
        n = np.bincount(q, minlength=n_q)
        col = np.arange(len(q)) - (np.cumsum(n) - n)[q]
        run = np.full((n_q, int(n.max())), -np.inf)
        run[q, col] = hi
        run = np.maximum.accumulate(run, axis=1)[q, col]
        start = np.ones(len(q), bool)
        start[1:] = (q[1:] != q[:-1]) | (lo[1:] - run[:-1] > gap)
        cluster = np.cumsum(start) - 1
        size = np.bincount(cluster)
        c_q = q[start]
        # the largest cluster of each section, the first of equal ones (as np.argmax)
        largest = np.zeros(n_q, int)
        np.maximum.at(largest, c_q, size)
        first = np.flatnonzero(size == largest[c_q])
        hit, at = np.unique(c_q[first], return_index=True)
        best = np.full(n_q, -1)
        best[hit] = first[at]
        keep = cluster == best[q]
        kq = q[keep]
        seg = np.flatnonzero(np.r_[True, kq[1:] != kq[:-1]])
        width[kq[seg]] = np.maximum.reduceat(hi[keep], seg) - np.minimum.reduceat(lo[keep], seg)
        top[kq[seg]] = np.maximum.reduceat(zt[keep], seg)
    return (width, top) if group is None else (width.reshape(n_groups, P), top.reshape(n_groups, P))


def sections(x: np.ndarray, Re: np.ndarray, vol: np.ndarray, layer: np.ndarray, g: Geometry,
             layers=None) -> dict:
    """Per (layer, station) cross-sections of the strand.

    Area: the volume of concrete each particle represents times the fraction of its effective
    sphere (radius ``r + h/2``) inside the slab ``|x - x_s| < slab/2``, over the slab thickness,
    so that the areas integrate to the deposited volume. Width and top: the strand is the union of
    its particles' effective spheres; it is cut by `CUTS` planes x = const spread over the slab,
    and each section's extent in y (over its largest group, no gap wider than a particle) and
    highest point are averaged. Height: top minus the top of the layer below (the substrate
    surface z = 0 for the first layer).

    Returns {(k, s): Section}.
    """
    out = {}
    layers = range(g.layers) if layers is None else layers
    half = 0.5 * g.slab
    gap = 2.0 * g.Re_max
    n_st = len(g.stations)
    layers = list(layers)
    lo, hi = g.stations[:, None] - half, g.stations[:, None] + half  # the slabs, (n_st, 1)
    planes = (lo + (np.arange(CUTS) + 0.5) / CUTS * g.slab).ravel()  # station-major
    # only particles within twice their radius of the stations' slabs reach a slab or a plane:
    # the others add exact zeros to the areas, and are left out of the array operations, which
    # take all stations and layers at once
    pos = np.full(max(int(layer.max(initial=0)), *layers, 0) + 2, -1)  # layer -> its place in `layers`
    pos[layers] = np.arange(len(layers))  # (pos[-1], for untagged particles, stays -1)
    near = (x[:, 0] > lo[0, 0] - 2.0 * Re) & (x[:, 0] < hi[-1, 0] + 2.0 * Re) & (pos[layer] >= 0)
    xn, Rn, ln = x[near], Re[near], pos[layer[near]]
    Vf = vol[near] * slab_fraction(xn[None, :, 0], Rn, lo, hi)  # (n_st, near)
    width, top = cuts(xn, Rn, planes, gap, ln, len(layers))
    width, top = width.reshape(len(layers), n_st, CUTS), top.reshape(len(layers), n_st, CUTS)
    inside = np.abs(xn[:, 0, None] - g.stations[None, :]) < half  # (near, n_st)
    per_layer = {}
    for j, k in enumerate(layers):
        sel = layer == k
        mine = ln == j
        row = np.zeros(int(sel.sum()))  # each area summed over all the layer's particles, in order
        c = near[sel]
        area = []
        for s in range(n_st):
            row[c] = Vf[s, mine]
            area.append(float(np.sum(row) / g.slab))
        per_layer[k] = (area, width[j], top[j], np.sum(inside[mine], axis=0))
    for s in range(n_st):
        base = 0.0
        for k in layers:
            area, width, top, count = per_layer[k]
            hit = ~np.isnan(width[s])
            if not hit.any():
                out[(k, s)] = Section(area[s], 0.0, base, 0.0, 0)
                continue
            w, tp = float(np.mean(width[s][hit])), float(np.mean(top[s][hit]))
            out[(k, s)] = Section(area[s], w, tp, tp - base, int(count[s]))
            base = tp
    return out


#: Neighbour-list capacity the strand needs (`SceneSetup.max_neighbours`): the engine would size
#: the list from the neighbourhoods at t = 0, but only the column in the nozzle is active then.
NEIGHBOUR_CAPACITY = 48


class Layers:
    """What both depositions share: layer tags, sections at the stations, the strand metrics and
    the buildability record (bottom-layer height loss, wall height loss, failure). A subclass
    sets ``g``, ``Re``, ``vol``, ``layer`` and says when layers are laid (`ready`, `layers_on`);
    it records a layer's tops at the stations in ``tops_done`` once it is laid (`record_tops`)."""

    def _init_layers(self, cfg: dict, g: Geometry, r: np.ndarray, volume: np.ndarray) -> None:
        self.cfg, self.g = cfg, g
        self.h = g.h
        self.n = len(r)
        self.Re = r + 0.5 * g.h
        self.R = r + g.h
        self.vol = volume
        self.layer = np.full(self.n, -1, int)  # layer that deposited each particle (-1: not yet)
        self.tops_done = {}  # layer -> per-station tops of that layer when it was laid
        self.laid_at = {}  # layer -> time it was laid, s
        self.loss_t, self.loss = [], []  # bottom-layer height loss history (s, m)
        self.failure = None  # (time s, layers on the substrate) of the first failure
        self.followed = {}  # layer -> its particles within the stations' slabs when it was laid
        self.z_laid = {}  # layer -> their mean height then, m
        self._chunk_key, self._chunk = None, None  # `active`: (solver, version) -> (indices, centres)
        self._tagged_key = None  # the chunk whose particles `tag` has tagged

    def active(self, sim) -> tuple[np.ndarray, np.ndarray]:
        """(indices, centres (k, 3) m) of the world's active particles, made once per chunk of
        steps: the host copies change only when the solver steps (its ``version``) or when the
        scene inserts particles, which drops them (`dropped`)."""
        key = sim.chunk_key
        if self._chunk_key != key:
            self._chunk, self._chunk_key = _active(sim), key
        return self._chunk

    def dropped(self) -> None:
        """The scene changed its particles on the host: `active` makes them again (and `tag`
        looks at them again)."""
        self._chunk_key = None
        self._tagged_key = None

    def layers_on(self, t: float) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def ready(self, t: float) -> list[tuple[int, int]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def tag(self, sim) -> None:
        """Give new particles their layer (the block deposition tags them when it places them)."""

    def record_tops(self, sim, k: int, t: float) -> None:
        """Layer k has just been laid: its tops at the stations, and its particles over the
        stations' slabs (centres within ``[D, L_p - D]``, give or take r + h/2) with their mean
        height (the buildability record follows these)."""
        sec = self.sections(sim, layers=[k])
        self.tops_done[k] = np.array([sec[(k, s)].top for s in range(len(self.g.stations))])
        self.laid_at[k] = t
        x = sim.positions()
        g = self.g
        middle = np.abs(x[:, 0] - 0.5 * g.Lp) < 0.5 * g.Lp - g.D + self.Re  # over the stations' slabs
        idx = np.flatnonzero(sim.active_mask() & (self.layer == k) & middle)
        self.followed[k] = idx
        self.z_laid[k] = float(np.mean(x[idx, 2])) if len(idx) else float("nan")

    def sections(self, sim, layers=None) -> dict:
        idx, x = self.active(sim)
        dep = self.layer[idx] >= 0
        idx = idx[dep]
        return sections(x[dep], self.Re[idx], self.vol[idx], self.layer[idx], self.g, layers)

    def summary(self, sim, pairs) -> dict:
        g = self.g
        sec = self.sections(sim) if pairs else {}
        rows = [sec[p] for p in pairs]
        if not rows:
            nan = float("nan")
            return dict(width=nan, height=nan, area=nan, top0=nan, collapsed=nan, torn=nan, stack=nan)
        width = np.array([r.width for r in rows])
        height = np.array([r.height for r in rows])
        area = np.array([r.area for r in rows])
        tops0 = [sec[p].top for p in pairs if p[0] == 0]
        top_layer = max(p[0] for p in pairs)
        stack = [sec[p].top for p in pairs if p[0] == top_layer]
        torn = bool(np.any(area < TORN_AREA * g.A_th))
        collapsed = bool(np.any(height < COLLAPSE_HEIGHT * g.t) or np.any(width > COLLAPSE_WIDTH * g.W_st))
        return dict(width=float(width.mean()), height=float(height.mean()), area=float(area.mean() / g.A_th),
                    top0=float(np.mean(tops0)) if tops0 else float("nan"), collapsed=float(collapsed),
                    torn=float(torn), stack=float(np.mean(stack)))

    # -- buildability -----------------------------------------------------------------------
    def losses(self, sim) -> tuple[float, float]:
        """(bottom, top) now, m, from the mean height of the particles a layer had over the
        stations' slabs when it was laid (a mean over tens of particles; the top of a slumped
        layer is set by whichever particle was pushed highest, and hid a 1.7 mm slump in one
        measured case): the bottom layer's height loss, twice the drop of its mean height since
        it was laid (a layer squashed by d lowers its mean by d/2), and the drop of the mean
        height of the highest layer laid since it was laid (how far the wall's top has sunk
        under it in this cycle). NaN before the first layer is laid."""
        if not self.followed:
            return float("nan"), float("nan")
        k = max(self.followed)
        z = sim.positions()[:, 2]
        mean = lambda idx: float(np.mean(z[idx])) if len(idx) else float("nan")  # noqa: E731
        return 2.0 * (self.z_laid[0] - mean(self.followed[0])), self.z_laid[k] - mean(self.followed[k])

    def watch(self, sim) -> tuple[float, float]:
        """Update the buildability record at time ``sim.time``: the bottom-layer loss history and
        the first failure (`failed`); returns the losses (`losses`)."""
        bottom, top = self.losses(sim)
        t = sim.time
        if math.isfinite(bottom):
            self.loss_t.append(t)
            self.loss.append(bottom)
        if self.failure is None and failed(bottom, top, self.g.t):
            self.failure = (t, self.layers_on(t))
        return bottom, top

    def layer_series(self, sim) -> dict:
        """The time series of both depositions (see `measure`)."""
        t = sim.time
        s = self.summary(sim, self.ready(t))
        bottom, top = self.watch(sim)
        return {
            "strand_width_t": (s["width"], "m", "strand width, mean over the stations passed so far"),
            "strand_height_t": (s["height"], "m", "strand layer height, mean over the stations passed so far"),
            "area_ratio_t": (s["area"], "1", "strand cross-section over (pi D^2/4) U/V, mean over the stations "
                                           "passed so far"),
            "bottom_layer_top": (s["top0"], "m", "top of the first layer, mean over the stations passed"),
            "bottom_layer_loss_t": (bottom, "m", "height loss of the bottom layer since it was laid: twice the drop "
                                                 "of the mean height of its particles over the stations' slabs (NaN "
                                                 "before)"),
            "top_layer_drop_t": (top, "m", "drop of the mean height of the particles of the highest layer laid over "
                                           "the stations' slabs since it was laid (NaN before the first layer)"),
            "layers_laid_t": (float(self.layers_on(t)), "1", "layers on the substrate (laid or being laid)"),
        }

    def layer_metrics(self, sim) -> dict:
        """The final metrics of both depositions (see `finish`)."""
        g = self.g
        pairs = [(k, s) for k in range(g.layers) for s in range(len(g.stations))]
        self.tag(sim)
        s = self.summary(sim, pairs)
        bottom, _ = self.watch(sim)
        loss = 0.0  # the run ended with the first layer: nothing has loaded it yet
        if 0 in self.tops_done:
            sec = self.sections(sim, layers=[0])
            loss = float(np.mean(self.tops_done[0] - np.array([sec[(0, st)].top for st in range(len(g.stations))])))
        n_fail, t_fail = (float("nan"), float("nan")) if self.failure is None else (self.failure[1], self.failure[0])
        rate = creep_rate(np.asarray(self.loss_t), np.asarray(self.loss), g.T_cycle)
        grav = float(np.linalg.norm(self.cfg["solver"]["gravity"]))
        mat = MaterialParams.from_config(self.cfg["material"])
        tau0, A = linear_build_up(mat)
        n_max = roussel_layers(tau0, A, mat.density, grav, g.t, g.T_cycle)
        return {
            "strand_width": Quantity(s["width"], "m", "strand width (extent of the effective spheres r + h/2 in y), "
                                                     "mean over stations and layers"),
            "strand_height": Quantity(s["height"], "m", "layer height of the strand (top minus the top of the layer "
                                                       "below), mean over stations and layers"),
            "area_ratio": Quantity(s["area"], "1", "strand cross-section (volume represented / slab thickness) over "
                                                  "the mass-conservation area (pi D^2/4) U/V, mean over stations and layers"),
            "stadium_width": Quantity(g.W_st, "m", "width of a stadium of the extruded area and the layer height, "
                                                   "A/t + t (1 - pi/4)"),
            "width_ratio": Quantity(s["width"] / g.W_st, "1", "strand width over the stadium width"),
            "stack_height": Quantity(s["stack"], "m", "top of the last layer above the substrate, mean over stations"),
            "height_loss": Quantity(loss, "m", "drop of the first layer's top between the time it was laid (the end of "
                                               "its pass, or the block's landing) and the end of the run, mean over "
                                               "stations"),
            "collapsed": Quantity(s["collapsed"], "1", f"1 if a layer at a station is lower than {COLLAPSE_HEIGHT:g} "
                                                      f"layer heights or wider than {COLLAPSE_WIDTH:g} stadium widths"),
            "torn": Quantity(s["torn"], "1", f"1 if a layer has a gap: a station with less than {TORN_AREA:g} of "
                                             "the expected cross-section"),
            "bottom_layer_loss": Quantity(bottom, "m", "height loss of the bottom layer between the time it was laid and "
                                                       "the end of the run: twice the drop of the mean height of its "
                                                       "particles over the stations' slabs"),
            "cycle_time": Quantity(g.T_cycle, "s", "layer cycle time: from the start of one layer to the start of the next"),
            "layers_printed": Quantity(float(self.layers_on(sim.time)), "1", "layers on the substrate at the end of the run"),
            "layers_at_failure": Quantity(float(n_fail), "1",
                                          f"layers on the substrate when the wall first failed (bottom-layer height loss "
                                          f"> {FAIL_BOTTOM:g} t, or the highest layer sunk by > {FAIL_TOP:g} t since it "
                                          f"was laid); NaN: it stood"),
            "failure_time": Quantity(float(t_fail), "s", "time of the first failure (NaN: the wall stood)"),
            "bottom_layer_creep_rate": Quantity(rate, "m s-1", "rate of the bottom layer's height loss over the last "
                                                               "cycle time of the run (least squares over the snapshots)"),
            "roussel_layers": Quantity(n_max, "1", "Roussel's layers at failure n_max = sqrt(3) tau0 / (rho g t - "
                                                   "sqrt(3) A t_c) of the contact tau0 and A = A_thix (+ tau0 / T with "
                                                   "thixotropy of m = 0; NaN for m > 0) (inf: never fails)"),
        }


class NozzlePrint(Layers):
    """State of one print case on the host: the plan, the batches, layer tags, hooks."""

    def __init__(self, cfg: dict, rng: np.random.Generator):
        g = geometry(cfg)
        self.plan = plan(g)
        b = self.b = make_batches(g, cfg, rng)
        self._init_layers(cfg, g, b.r, b.volume)
        self.next_batch = b.n_prefill  # index of the next batch to insert
        self.cycle = 0  # current piston cycle (0: the prefill cycle)
        self.c_piston = g.r_max + 0.5 * g.h + g.p_n  # zero-stress distance of a batch plane below the piston
        self.piston_top = b.plane0 + (b.n_prefill - 1) * b.s_z + self.c_piston - g.t  # above the tip
        # room above the nominal top for a column compressed by up to two batch spacings
        self.bore_length = self.piston_top + 2.0 * b.s_z + g.r_max + g.h
        self.cycle_top = np.full(len(b.speeds), self.piston_top)  # piston height at each cycle start
        self.piston_frozen = None  # piston height above the tip once extrusion stopped
        self.V_dep_end = None  # deposited volume at the end of extrusion
        self.V_dep0 = None  # volume out of the nozzle at t = 0 (the start plug)
        self.first_of = np.searchsorted(b.batch, np.arange(b.batch.max() + 2))

    def layers_on(self, t: float) -> int:
        """Passes begun by time t (the layer being printed counts)."""
        return min(self.g.layers, sum(1 for s in self.plan.segments if s.kind == "pass" and s.t0 <= t))

    # -- kinematics ---------------------------------------------------------------------
    def piston_height(self, t: float) -> float:
        """Piston core height above the tip, m."""
        if self.piston_frozen is not None:
            return self.piston_frozen
        c = self.cycle
        return self.cycle_top[c] - self.b.speeds[c] * (t - self.b.cycle_start[c])

    def batch_positions(self, k: int, tip: np.ndarray, piston: float) -> tuple[np.ndarray, slice]:
        lo, hi = self.first_of[k], self.first_of[k + 1]
        off = self.b.offset[lo:hi]
        plane = tip[2] + piston - self.c_piston
        x = np.column_stack([tip[0] + off[:, 0], tip[1] + off[:, 1], plane + off[:, 2]])
        return x, slice(lo, hi)

    def walls(self) -> list[WallSpec]:
        g = self.g
        tip, vel, _ = self.plan.at(0.0)
        sub = substrate(g, self.cfg)
        # the tube's core starts one padding above the tip, so that the material surface under
        # its rim (core minus padding) is at the tip height, as for the substrate and the bore
        bore = WallSpec(kind=WallKind.CYLINDER, origin=tip + np.array([0.0, 0.0, g.p_n]), axis=np.array([0.0, 0.0, 1.0]),
                        velocity=vel.copy(), radius0=0.5 * g.D + g.p_n, length=self.bore_length - g.p_n, inside=True,
                        padding=g.p_n, name="nozzle")
        piston = WallSpec(kind=WallKind.PLANE, origin=tip + np.array([0.0, 0.0, self.piston_top]),
                          axis=np.array([0.0, 0.0, -1.0]),
                          velocity=vel + np.array([0.0, 0.0, -self.b.speeds[0]]), padding=g.p_n, name="piston")
        return [sub, bore, piston]

    # -- bookkeeping ----------------------------------------------------------------------
    def in_bore(self, x: np.ndarray, idx: np.ndarray, t: float) -> np.ndarray:
        """Fraction (0..1) of the effective spheres of particles `idx` (centres `x`) still
        inside the nozzle: the part above the tip plane, for centres within the bore radius."""
        tip, _, _ = self.plan.at(t)
        rho = np.hypot(x[:, 0] - tip[0], x[:, 1] - tip[1])
        within = (rho < 0.5 * self.g.D + self.g.p_n) & (x[:, 2] < tip[2] + self.bore_length + self.R[idx])
        return np.where(within, 1.0 - _sphere_below(tip[2] - x[:, 2], self.Re[idx]), 0.0)

    def deposited_volume(self, sim) -> float:
        """Volume of concrete out of the nozzle since t = 0 (the start plug under the nozzle at
        t = 0 left out), m^3."""
        idx, x = self.active(sim)
        out = float(np.sum(self.vol[idx] * (1.0 - self.in_bore(x, idx, sim.time))))
        if self.V_dep0 is None:
            self.V_dep0 = out
        return out - self.V_dep0

    def extruded_volume(self, t: float) -> float:
        return self.g.Q * min(t, self.g.T_ext)

    def tag(self, sim) -> None:
        """Give particles that have left the bore the layer being printed (once per chunk of
        steps: until the solver steps or the scene inserts particles, a second call would find
        the same particles in the same places)."""
        key = sim.chunk_key
        if self._tagged_key == key:
            return
        idx, x = self.active(sim)
        new = self.layer[idx] < 0
        if new.any():
            t = sim.time
            out = self.in_bore(x[new], idx[new], t) < 0.5
            _, _, seg = self.plan.at(t)
            self.layer[idx[new][out]] = seg.layer
        self._tagged_key = key

    # -- hooks ----------------------------------------------------------------------------
    def on_event(self, sim, t: float) -> None:
        now = sim.time
        if self.V_dep0 is None:
            self.deposited_volume(sim)  # records the start plug
        # the tags only feed the records; the batch inserted below stays in the bore, so they
        # are the same after it (and may wait: `World.later`)
        sim.later(self.tag)
        tip, vel, seg, due = self._batch_due(sim)
        b = self.b
        if due:
            self.cycle = self.next_batch - b.n_prefill + 1
            self.cycle_top[self.cycle] = self._insertion_height(sim, tip)
            x, sl = self.batch_positions(self.next_batch, tip, self.cycle_top[self.cycle])
            v = np.tile(vel + np.array([0.0, 0.0, -b.speeds[self.cycle]]), (sl.stop - sl.start, 1))
            sim.activate(np.arange(sl.start, sl.stop), x, v)
            self.dropped()
            self.next_batch += 1
        if not seg.extruding and self.piston_frozen is None:
            self.piston_frozen = self.piston_height(self.g.T_ext)
            self.V_dep_end = self.deposited_volume(sim)
        piston = self.piston_height(now)
        sim.set_wall_motion(NOZZLE, tip + np.array([0.0, 0.0, self.g.p_n]), vel)
        pv = vel if self.piston_frozen is not None else vel + np.array([0.0, 0.0, -b.speeds[self.cycle]])
        sim.set_wall_motion(PISTON, tip + np.array([0.0, 0.0, piston]), pv)
        # a pass just ended: remember its tops (for the height loss of lower layers)
        idx = self.plan.index(now + 0.5 * sim.dt)
        if idx > 0:
            prev = self.plan.segments[idx - 1]
            if prev.kind == "pass" and prev.layer not in self.tops_done and now - prev.t1 < 2 * sim.dt + 1e-12:
                sim.later(lambda world, k=prev.layer: self.record_tops(world, k, now))

    def _batch_due(self, sim):
        """(tip, its velocity, the plan's segment, whether the next batch goes in) at this stop."""
        tip, vel, seg = self.plan.at(sim.time, reach=0.5 * sim.dt)
        k_ext = self.next_batch - self.b.n_prefill
        due = seg.extruding and k_ext < len(self.b.times) and sim.time >= self.b.times[k_ext] - 0.5 * sim.dt
        return tip, vel, seg, due

    def event_queries(self, sim, t: float) -> list:
        """The clearance query of this stop's batch, if one goes in (`_insertion_height`)."""
        tip, _, _, due = self._batch_due(sim)
        return [self._insertion_query(tip)] if due else []

    def _insertion_query(self, tip) -> ClearanceQuery:
        new, sl = self.batch_positions(self.next_batch, tip, self.piston_top)
        return ClearanceQuery(new, self.b.r[sl], 0.5 * self.g.h, 2.0 * self.g.a)

    def _insertion_height(self, sim, tip) -> float:
        """Piston height above the tip for the next batch: the top of the stroke, or higher where
        a particle of the new batch would come closer to one already there than halfway into the
        soft mortar range (``r_i + r_j + h/2``; the extrusion pressure squeezes the top of the
        column into the piston's padding). The new batch (and the piston) are then raised just
        enough: a batch never lands in hard contact."""
        height = self.piston_top + sim.clearance(self._insertion_query(tip))
        if height > self.bore_length - self.g.r_max - self.g.h:
            from warpdfc.errors import CaseFailure

            raise CaseFailure(
                f"the material column in the nozzle is compressed by more than two batch spacings "
                f"({2 * self.b.s_z:.3g} m): the extrusion pressure is too high for the mortar stiffness "
                "(raise material.E_Nm, or lower tau0 or eta_inf)", sim.steps)
        return height

    def ready(self, t: float) -> list[tuple[int, int]]:
        """(layer, station) pairs the nozzle has passed by at least one diameter."""
        out = []
        g = self.g
        for seg in self.plan.segments:
            if seg.kind != "pass" or seg.t0 > t:
                continue
            x_now = seg.p0[0] + seg.vel[0] * (min(t, seg.t1) - seg.t0)
            for s, xs in enumerate(g.stations):
                passed = (x_now - xs) * np.sign(seg.vel[0]) >= 0.5 * g.slab + g.D or t >= seg.t1
                if passed:
                    out.append((seg.layer, s))
        return out

    def measure(self, sim) -> dict:
        self.tag(sim)
        t = sim.time
        nozzle_outside = self._outside_count(sim)
        return {
            "deposited_volume_t": (self.deposited_volume(sim), "m3", "volume of concrete out of the nozzle since t = 0"),
            "extruded_volume_t": (self.extruded_volume(t), "m3", "flux times extrusion time, Q min(t, T)"),
            **self.layer_series(sim),
            "nozzle_outside": (float(nozzle_outside), "1",
                               "particles outside the nozzle's tube within its height (material climbing the nozzle)"),
        }

    def finish(self, sim):
        g = self.g
        metrics = self.layer_metrics(sim)
        V_dep = self.V_dep_end if self.V_dep_end is not None else self.deposited_volume(sim)
        T = min(sim.time, g.T_ext)
        V_ext = g.Q * T
        metrics["deposited_volume"] = Quantity(V_dep, "m3", "volume of concrete out of the nozzle at the end of extrusion")
        metrics["extruded_volume"] = Quantity(V_ext, "m3", "extrusion flux times extrusion time")
        err = abs(V_dep - V_ext) / V_ext if V_ext > 0 else float("nan")
        return metrics, (err, "1", "mass-conservation residual |V_deposited - Q T| / (Q T) at the end of extrusion T "
                                   "(startup, batch granularity and material held back in the nozzle)")

    def _outside_count(self, sim) -> int:
        _, x = self.active(sim)
        tip, _, _ = self.plan.at(sim.time)
        rho = np.hypot(x[:, 0] - tip[0], x[:, 1] - tip[1])
        s = x[:, 2] - tip[2]
        return int(np.sum((rho > 0.5 * self.g.D + self.g.p_n) & (s > 0) & (s < self.bore_length)))



class BlockPrint(Layers):
    """`deposition: block`: no nozzle; layer k is placed at rest as a ready-made strand block
    (`make_blocks`) at ``k cycle_time``, its base at its nominal height ``k t`` or on the top of
    the stack under it where that is higher (no new particle closer than the zero-stress distance
    to one already there). A printer's nozzle keeps to its nominal path, so a block laid on a
    sagging wall falls the sag. No block is laid once the wall has failed (`failed`)."""

    def __init__(self, cfg: dict, rng: np.random.Generator):
        g = geometry(cfg)
        b = self.b = make_blocks(g, cfg, rng)
        self._init_layers(cfg, g, b.r, b.volume)
        self.first_of = np.searchsorted(b.layer, np.arange(g.layers + 1))
        self.next_layer = 0  # index of the next block to place

    def layers_on(self, t: float) -> int:
        return self.next_layer

    def ready(self, t: float) -> list[tuple[int, int]]:
        return [(k, s) for k in range(self.next_layer) for s in range(len(self.g.stations))]

    def block_positions(self, sim, k: int) -> tuple[np.ndarray, slice]:
        """Centres of block k: put down on the wall under it, its closest pair at the zero-stress
        distance ``r_i + r_j + h`` and none closer, or at its nominal base ``k t`` where nothing
        is under it. A printer's nozzle keeps to its path, but a block dropped from there onto a
        wall that has settled would land with a jolt that no nozzle gives."""
        sl = slice(self.first_of[k], self.first_of[k + 1])
        q = self._block_query(k)
        return q.new + np.array([0.0, 0.0, sim.clearance(q)]), sl

    def _block_query(self, k: int) -> ClearanceQuery:
        sl = slice(self.first_of[k], self.first_of[k + 1])
        return ClearanceQuery(self.b.x_rel[sl] + np.array([0.0, 0.0, k * self.g.t]), self.b.r[sl], self.g.h,
                              2.0 * self.g.a, lower=True)

    def _block_due(self, sim) -> bool:
        return self.next_layer < self.g.layers and sim.time >= self.next_layer * self.g.T_cycle - 0.5 * sim.dt

    def event_queries(self, sim, t: float) -> list:
        """The clearance query of the block this stop puts down, if any (`block_positions`)."""
        return [self._block_query(self.next_layer)] if self._block_due(sim) and self.failure is None else []

    def on_event(self, sim, t: float) -> None:
        k = self.next_layer
        if not self._block_due(sim):
            return
        self.watch(sim)  # a failure under the k layers already there counts before block k loads them
        if self.failure is not None:
            # the print stops at the failure, as a printer's operator would: blocks put down on
            # a collapsed wall fell onto it from their nominal height, and in tall walls sprayed
            # particles out of the domain, which ended the case as an error without its record
            return
        x, sl = self.block_positions(sim, k)
        sim.activate(np.arange(sl.start, sl.stop), x, np.zeros((sl.stop - sl.start, 3)))
        self.dropped()
        self.layer[sl] = k
        self.next_layer = k + 1
        now = sim.time
        sim.later(lambda world: self.record_tops(world, k, now))

    def walls(self) -> list[WallSpec]:
        return [substrate(self.g, self.cfg)]

    def measure(self, sim) -> dict:
        return self.layer_series(sim)

    def finish(self, sim):
        return self.layer_metrics(sim), (float("nan"), "1", "none: a block deposition places the strand's volume "
                                                            "exactly (no extrusion to conserve)")


def substrate(g: Geometry, cfg: dict) -> WallSpec:
    """The rough substrate: a padded plane whose material surface is z = 0 (`SUBSTRATE_GRIP`)."""
    return WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, 0.0, -g.p_s]), axis=np.array([0.0, 0.0, 1.0]),
                    padding=g.p_s, name="substrate",
                    material={"tau0": SUBSTRATE_GRIP * MaterialParams.from_config(cfg["material"]).tau0} if SUBSTRATE_GRIP != 1 else {})


def build_blocks(cfg: dict, rng: np.random.Generator) -> SceneSetup:
    scene = BlockPrint(cfg, rng)
    g, n = scene.g, scene.n
    R_out = g.r_max + g.h
    x = np.zeros((n, 3))  # parked on a line far below the substrate until placed
    x[:, 0] = np.arange(n) * 2.5 * R_out
    x[:, 2] = -1.0 - 10 * R_out
    # room for a wall that spreads as it collapses: its whole volume one particle thick
    margin = g.D + g.W_st + g.layers * g.A_th * g.Lp / (2.0 * g.Re_max * g.Lp)
    bounds = (np.array([-margin, -margin, -(g.p_s + R_out)]), np.array([g.Lp + margin, margin, (g.layers + 2) * g.t + g.D]))
    setup = SceneSetup(
        x=x, aggregate_radius=scene.b.r.copy(), mortar_thickness=np.full(n, g.h), density=scene.b.rho_s,
        v=np.zeros((n, 3)), active=np.zeros(n, bool), walls=scene.walls(),
        needs=Needs(spin=spins(cfg), orientation=spins(cfg) and "q" in cfg["output"]["fields"], hard_contacts=True,
                    insertion=True),
        bounds=bounds, events=[k * g.T_cycle for k in range(g.layers)], on_event=scene.on_event,
        event_queries=scene.event_queries,
        measure=scene.measure, finish=scene.finish, max_neighbours=NEIGHBOUR_CAPACITY,
    )
    setup.scene = scene  # for tests and scripts
    return setup


def build(cfg: dict, rng: np.random.Generator) -> SceneSetup:
    if cfg["scene"].get("deposition", "nozzle") == "block":
        return build_blocks(cfg, rng)
    scene = NozzlePrint(cfg, rng)
    g, b = scene.g, scene.b
    n = scene.n
    # parking: a line far below the substrate, spaced by more than two outer diameters
    R_out = g.r_max + g.h
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * 2.5 * R_out
    x[:, 2] = -1.0 - 10 * R_out
    v = np.zeros((n, 3))
    active = np.zeros(n, bool)
    tip, vel, _ = scene.plan.at(0.0)
    # prefill: the bore full up to the piston, moving with the nozzle and the piston
    for k in range(b.n_prefill):
        piston = scene.piston_top - (b.n_prefill - 1 - k) * b.s_z
        xk, sl = scene.batch_positions(k, tip, piston)
        x[sl] = xk
        v[sl] = vel + np.array([0.0, 0.0, -b.speeds[0]])
        active[sl] = True
    walls = scene.walls()
    z_top = g.layers * g.t + g.D + scene.bore_length + g.D
    margin = g.D + g.W_st
    bounds = (np.array([-margin, -margin, -(g.p_s + R_out)]), np.array([g.Lp + margin, margin, z_top]))
    events = sorted({0.0, *b.times.tolist(), *scene.plan.boundaries})
    setup = SceneSetup(
        x=x, aggregate_radius=b.r.copy(), mortar_thickness=np.full(n, g.h), density=b.rho_s, v=v, active=active,
        walls=walls, needs=Needs(spin=spins(cfg), orientation=spins(cfg) and "q" in cfg["output"]["fields"], hard_contacts=True,
                                 insertion=True),
        bounds=bounds, events=events, on_event=scene.on_event, event_queries=scene.event_queries,
        measure=scene.measure, finish=scene.finish,
        max_neighbours=NEIGHBOUR_CAPACITY,
    )
    setup.scene = scene  # for tests and scripts
    return setup


class PrintScene(Scene):
    kind = "print"
    schema = {
        "nozzle_diameter": num(0.02, "m", "nozzle diameter", gt=0),
        "nozzle_speed": num(0.05, "m s-1", "nozzle travel speed", gt=0, le=1),
        "extrusion_speed": num(0.05, "m s-1", "mean material speed in the nozzle", gt=0),
        "layer_height": num(0.012, "m", "layer height", gt=0),
        "layers": integer(1, "1", "number of layers", ge=1),
        "path_length": num(0.15, "m", "print path length", gt=0),
        "stations": integer(5, "1", "number of measuring stations along the path", ge=1),
        "substrate_padding": num(None, "m", "substrate padding", ge=0,
                                 null="the mortar thickness"),
        "nozzle_padding": num(None, "m", "nozzle padding", ge=0, null="the mortar thickness"),
        "deposition": choice("nozzle", ("nozzle", "block"), "how layers are laid",
                             "nozzle: extruded through the moving nozzle; block: each layer placed at "
                             "rest as a ready-made block of the strand's section every cycle_time"),
        "cycle_time": num(None, "s", "layer cycle time", gt=0,
                          null="(path_length + layer_height) / nozzle_speed",
                          doc="time between the starts of successive layers; only with deposition: "
                              "block"),
    }
    convergence_metric = "strand_width"
    summary_metrics = ("strand_width", "strand_height", "area_ratio")

    @classmethod
    def check_keys(cls, cfg: dict) -> None:
        sc = cfg["scene"]
        tmax = sc["nozzle_diameter"] * math.sqrt(sc["extrusion_speed"] / sc["nozzle_speed"])
        if sc["layer_height"] > tmax:
            raise make_error(
                "scene.layer_height", sc["layer_height"],
                f"must be <= nozzle_diameter * sqrt(extrusion_speed / nozzle_speed) = "
                f"{tmax:.6g} m (the diameter of a round strand of the extruded area)")

    @classmethod
    def traits(cls, cfg: dict) -> dict:
        return dict(super().traits(cfg), spin=spins(cfg))

    @classmethod
    def imposed_speeds(cls, cfg: dict, data, mortar_thickness: float) -> list[tuple[str, float, str]]:
        sc = cfg["scene"]
        if sc.get("deposition", "nozzle") != "nozzle":  # a block print imposes none
            return []
        return [("scene.nozzle_speed", float(sc["nozzle_speed"]), "wall"),
                ("scene.extrusion_speed", float(sc["extrusion_speed"]), "wall")]

    @classmethod
    def check(cls, cfg: dict) -> None:
        check(cfg)

    @classmethod
    def build(cls, cfg: dict, rng: np.random.Generator) -> SceneSetup:
        return build(cfg, rng)
