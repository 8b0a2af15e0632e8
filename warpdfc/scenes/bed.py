"""Scene ``bed``: a dense bed of equal spheres settling under gravity in an open-topped box.

The particles start on a jittered simple-cubic lattice at the zero-stress distance
``L0 = 2 r + h`` (or ``scene.lattice_spacing``), in a block whose height is ``box_aspect``
times its width; the box is a padded axis-aligned box (inside, open top). This is the scene of
``warpdfc bench``. Uses: pair kernel, wall kernel (box), spin, hard-contact history.
Metrics (`warpdfc.scenes.base.final_state_metrics`): ``centroid_height`` (the bed's centre of
mass at the end), ``final_kinetic_energy`` and ``energy_residual`` (the energy balance's
bookkeeping residual). ``error``: the relative error bar of ``centroid_height`` (docs/error-bars.md).
"""
from __future__ import annotations

import math

import numpy as np

from warpdfc.config.schema import integer, num
from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.base import Needs, Scene, SceneSetup, final_state_metrics
from warpdfc.walls.base import WallKind, WallSpec


def lattice(n: int, spacing: float, aspect: float) -> np.ndarray:
    """`n` points of a simple-cubic lattice block nx*ny*nz, nz ~ aspect * nx, from the origin."""
    nx = max(1, math.ceil((n / aspect) ** (1.0 / 3.0)))
    nz = math.ceil(n / (nx * nx))
    idx = np.stack(np.meshgrid(np.arange(nx), np.arange(nx), np.arange(nz), indexing="ij"), -1).reshape(-1, 3)
    idx = idx[np.lexsort((idx[:, 0], idx[:, 1], idx[:, 2]))][:n]  # fill layer by layer from the bottom
    return idx * spacing


class BedScene(Scene):
    kind = "bed"
    summary_metrics = ("centroid_height",)
    schema = {
        "particles": integer(1000, "1", "number of particles", ge=1),
        "lattice_spacing": num(None, "m", "lattice spacing", gt=0, null="automatic"),
        "jitter": num(0.05, "1", "random jitter of the lattice, fraction of the spacing",
                      ge=0, lt=0.5),
        "box_aspect": num(1.0, "1", "box height / width of the lattice block", gt=0),
    }

    @classmethod
    def check_start(cls, cfg: dict, max_interpenetration: float) -> None:
        sc = cfg["scene"]
        mat = MaterialParams.from_config(cfg["material"])
        r, h = mat.aggregate_radius.largest, mat.mortar_thickness
        spacing = float(sc.get("lattice_spacing") or (2 * r + h))
        jitter = float(sc.get("jitter", 0.05))
        closest = spacing * (1.0 - 2.0 * jitter)  # two neighbours jittered towards each other
        depth = (2 * r - closest) / r
        if depth > max_interpenetration:
            allowed = (1.0 - (2 * r - max_interpenetration * r) / spacing) / 2.0
            raise InputError(
                "scene.jitter", jitter,
                f"must be <= {max(allowed, 0.0):.3g}: the lattice (spacing {spacing:.3g} m) jittered by "
                f"{jitter:g} of the spacing can start neighbouring aggregates (r = {r:.3g} m) interpenetrating by "
                f"{depth:.3g} r, more than {max_interpenetration:g} r (a thin mortar, h/r = {h / r:.3g}, "
                f"leaves little room); lower scene.jitter or raise the spacing")

    @classmethod
    def build(cls, cfg: dict, rng: np.random.Generator) -> SceneSetup:
        sc, mat = cfg["scene"], MaterialParams.from_config(cfg["material"])
        n = int(sc["particles"])
        r = mat.aggregate_radius.largest  # equal spheres: the largest radius of the spec
        h = mat.mortar_thickness
        spacing = float(sc.get("lattice_spacing") or (2 * r + h))
        jitter = float(sc.get("jitter", 0.05)) * spacing
        pts = lattice(n, spacing, float(sc.get("box_aspect", 1.0)))
        pts = pts + rng.uniform(-jitter, jitter, pts.shape)
        pad = h
        wall_gap = r + 0.5 * h + pad  # zero-stress distance from a wall core
        x = pts + wall_gap + jitter
        hi = x.max(0) + wall_gap + jitter
        top = hi[2] + 4 * spacing
        box = WallSpec(kind=WallKind.BOX, origin=np.array([hi[0] / 2, hi[1] / 2, top / 2]),
                       half=np.array([hi[0] / 2, hi[1] / 2, top / 2]), inside=True, open_top=True, padding=pad)
        margin = 4 * spacing
        return SceneSetup(
            x=x,
            aggregate_radius=np.full(n, r),
            mortar_thickness=np.full(n, h),
            density=mat.density,
            walls=[box],
            needs=Needs(spin=True, orientation="q" in cfg["output"]["fields"], hard_contacts=True),
            bounds=(np.array([-margin, -margin, -margin]),
                    np.array([hi[0] + margin, hi[1] + margin, top + 10 * margin])),
            finish=final_state_metrics,
        )
