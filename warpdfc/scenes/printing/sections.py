"""Strand cross-sections: particles cut by the measuring planes across the path, clustered into
strands, and the metrics of a section (width, height, area; `sections`). SI."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from warpdfc.scenes.printing.plan import Geometry


#: Planes that cut the strand at a station (spread over the station's slab) for width and height.
CUTS = 5


def sphere_below(u: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Fraction of the volume of a sphere of radius R lying below a plane at height u above its
    centre (u may be negative)."""
    u = np.clip(u, -R, R)
    return 0.5 + 0.75 * u / R - 0.25 * (u / R) ** 3


def slab_fraction(xc: np.ndarray, R: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Fraction of each sphere (centre coordinate `xc`, radius `R`) between planes lo < hi."""
    return sphere_below(hi - xc, R) - sphere_below(lo - xc, R)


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
    lo_sorted, hi_so_far = lo[order], np.maximum.accumulate(hi[order])
    cut = np.flatnonzero(lo_sorted[1:] - hi_so_far[:-1] > gap)
    edges = np.concatenate([[0], cut + 1, [len(lo_sorted)]])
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


#: Along a toolpath a station's section takes the particles within this many stadium widths of
#: the path's line there (a collapsed strand, flagged at twice the stadium width, still fits;
#: the other walls of a square or a cylinder stay out).
STATION_REACH = 2.0


def station_frames(x: np.ndarray, station) -> np.ndarray:
    """Centres `x` in the frame of a toolpath `station` (`route.Station`): along the path's
    tangent from its point, across it (to the left, seen from +z), and z."""
    d = x[:, :2] - station.point
    across = np.array([-station.tangent[1], station.tangent[0]])
    return np.column_stack([d @ station.tangent, d @ across, x[:, 2]])


def path_sections(x: np.ndarray, Re: np.ndarray, vol: np.ndarray, layer: np.ndarray, g: Geometry,
                  layers=None, stations=None) -> dict:
    """`sections` at the stations of a toolpath (`g.route`, or `stations`: `route.Station` frames):
    each station cut in its own frame (`station_frames`), by planes across the path, from the
    particles within `STATION_REACH` stadium widths of the path's line there. Returns
    {(k, s): Section}."""
    out = {}
    one = replace(g, stations=np.zeros(1))
    for s, station in enumerate(g.route.stations if stations is None else stations):
        local = station_frames(x, station)
        near = np.abs(local[:, 1]) < STATION_REACH * g.W_st
        for (k, _), section in sections(local[near], Re[near], vol[near], layer[near], one, layers).items():
            out[(k, s)] = section
    return out
