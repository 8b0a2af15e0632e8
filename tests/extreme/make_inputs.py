"""Writes the particle files (.npz) of the extreme matrix next to this script, deterministically.

    python tests/extreme/make_inputs.py

Lengths in m. Every file is small (at most a few hundred particles).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def lattice(nx, ny, nz, spacing, origin=(0.0, 0.0, 0.0)):
    idx = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1).reshape(-1, 3)
    return idx * spacing + np.asarray(origin, float)


def rsa(radii, h, lo, hi, rng, gap=0.0):
    """Random sequential addition: centres in the box [lo, hi] (with each particle's zero-stress
    distance r + h/2 from the faces), pairs at least ``r_i + r_j + h + gap`` apart (no overlap of
    the zero-stress spheres), largest first."""
    order = np.argsort(-radii)
    pts = np.zeros((len(radii), 3))
    placed = []
    for i in order:
        c = radii[i] + 0.5 * h
        for _ in range(20000):
            p = rng.uniform(np.asarray(lo) + c, np.asarray(hi) - c)
            if all(np.linalg.norm(p - pts[j]) >= radii[i] + radii[j] + h + gap for j in placed):
                break
        else:
            raise RuntimeError("box too small for the particles")
        pts[i] = p
        placed.append(i)
    return pts


def main():
    rng = np.random.default_rng(2024)
    r, h = 0.002, 0.0015
    out = {}
    # three layers of a simple-cubic block resting on a floor (plane z = 0, padding 1.5 mm): the
    # bottom layer at the wall's zero-stress distance r + h/2 + p, neighbours at 2 r + h
    L0 = 2 * r + h
    out["pile"] = dict(x=lattice(5, 4, 3, L0, (0.0, 0.0, r + 0.5 * h + h)), r=np.full(60, r))
    # a block in a closed box (for a piston): 4 x 4 x 4 at the zero-stress distance
    out["boxed"] = dict(x=lattice(4, 4, 4, L0, (r + h, r + h, r + h)), r=np.full(64, r))
    # starting overlapped, no walls: mortar squeezed to 97.5 % of its range, aggregates apart
    out["overlap_mortar"] = dict(x=lattice(3, 3, 3, 2 * r + 0.025 * h), r=np.full(27, r))
    # aggregates interpenetrating by 5 % of r (allowed) and by 40 % of r (refused)
    out["overlap_aggregate_slight"] = dict(x=lattice(3, 3, 3, 2 * r - 0.05 * r), r=np.full(27, r))
    out["overlap_aggregate_deep"] = dict(x=lattice(3, 3, 3, 2 * r - 0.4 * r), r=np.full(27, r))
    # uniform size distribution 1-3 mm (mortar 1.5 mm), loose, in a 36 mm box
    radii = rng.uniform(0.001, 0.003, 60)
    out["uniform"] = dict(x=rsa(radii, h, [0, 0, 0], [0.036, 0.036, 0.036], rng), r=radii)
    # size ratio 1:10: one 5 mm aggregate under 80 of 0.5 mm (mortar 0.5 mm), in a 24 mm box
    hs = 0.0005
    radii = np.concatenate([[0.005], np.full(80, 0.0005)])
    out["ratio10"] = dict(x=rsa(radii, hs, [0, 0, 0], [0.024, 0.024, 0.024], rng), r=radii)
    for name, arrays in out.items():
        np.savez(HERE / f"{name}.npz", **arrays)
        print(f"{name}.npz: {len(arrays['r'])} particles")


if __name__ == "__main__":
    main()
