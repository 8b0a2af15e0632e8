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
- Toolpath: with ``scene.path`` or ``scene.gcode`` the nozzle, the piston and the layers follow
  the path instead (`route.PathPlan`, `route.Flow`; docs/toolpaths.md, "The print scene").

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
Metrics: see `NozzlePrint.finish`; among them ``mass_residual``, the mass-conservation residual
``|V_deposited - Q T| / (Q T)`` at the end of extrusion T (deposited: out of the nozzle), which
was the case's ``error`` before the error bars; ``error`` is now the largest relative error bar of
``strand_width``, ``strand_height`` and ``area_ratio`` (docs/error-bars.md).
"""
from __future__ import annotations

import math

import numpy as np

from warpdfc.config.schema import OPTIONAL, choice, custom, integer, make_error, num
from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams
from warpdfc.result import Quantity
from warpdfc.scenes.base import ClearanceQuery, Needs, Scene, SceneSetup
from warpdfc.scenes.printing.plan import geometry, Geometry, plan
from warpdfc.scenes.printing.route import path_key, read_path
from warpdfc.scenes.printing.particles import block_planes, make_batches, make_blocks, MIN_BATCH, ring_pattern
from warpdfc.scenes.printing.sections import sphere_below
from warpdfc.scenes.printing.layers import Layers
from warpdfc.walls.base import WallKind, WallSpec


def _gives_e(sc: dict) -> bool:
    """Whether the G-code file of `sc` gives E values (some move lays a volume)."""
    return any(s.volume is not None for s in read_path(sc).segments)


def spins(cfg: dict) -> bool:
    """Particle spin is integrated: only with rolling resistance (see the module notes)."""
    return MaterialParams.from_config(cfg["material"]).rolling is not None


#: Yield stress of the substrate contacts over the mortar's (a rough bed the strand grips)
SUBSTRATE_GRIP = 10.0


#: Wall index of the substrate, the nozzle bore and the piston in `SceneSetup.walls`.
SUBSTRATE, NOZZLE, PISTON = 0, 1, 2


def check(cfg: dict) -> None:
    g = geometry(cfg)
    if g.route is not None:
        check_path(cfg, g)
        return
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


def check_path(cfg: dict, g: Geometry) -> None:
    """The checks of a print along a toolpath (docs/toolpaths.md, "The print scene"): the nozzle
    holds a batch, each layer's thickness is at least a particle and at most what its moves feed,
    the tip stays above the bed, the first layer holds the stations, the run covers the extrusion."""
    sc = cfg["scene"]
    key = path_key(sc)
    path = g.route.path
    Re = g.Re_max
    if g.rho_max <= 0 or len(np.concatenate(ring_pattern(g.rho_max, g.a))) < MIN_BATCH:
        raise InputError("scene.nozzle_diameter", g.D,
                         f"must hold at least {MIN_BATCH} particles across (largest effective diameter "
                         f"{2 * Re:.4g} m): use a wider nozzle or smaller particles")
    rates = g.flow.rates
    bore = math.pi * g.D * g.D / 4.0
    for layer in path.layers:
        where = next(path.segments[k].source for k in layer.segments if path.segments[k].extrudes)
        if layer.thickness < 2.0 * Re:
            raise InputError(where, f"layer {layer.index} at z = {layer.z:.6g} m",
                             f"a layer {layer.thickness:.4g} m above the one below (the bed for the first); it must "
                             f"be >= the effective diameter of the largest particle 2 (r + h/2) = {2 * Re:.4g} m (a "
                             f"layer is at least one particle thick, and layers rise)")
        for k in layer.segments:
            seg = path.segments[k]
            if not seg.extrudes or rates[k] <= 0:
                continue
            area = rates[k] / seg.speed  # the strand's section this move lays
            feed = math.sqrt(4.0 * area / math.pi)
            if layer.thickness > feed * (1 + 1e-9):
                what = ("its flow (pump at scene.extrusion_speed)" if seg.volume is None else "its volume")
                raise InputError(seg.source, f"layer {layer.index} of thickness {layer.thickness:.4g} m",
                                 f"a layer no thicker than the diameter of a round strand of the area this move "
                                 f"extrudes, sqrt(4 A / pi) = {feed:.4g} m (A = {area:.4g} m2 from {what} over its "
                                 f"speed {seg.speed:.4g} m/s; the bore's area is {bore:.4g} m2)")
    low = min(min(s.start[2], s.end[2]) for s in path.segments)
    if low < 2.0 * Re:
        seg = next(s for s in path.segments if min(s.start[2], s.end[2]) == low)
        raise InputError(seg.source, f"z = {low:.6g} m", f"a nozzle tip at least 2 (r + h/2) = {2 * Re:.4g} m above "
                         "the bed (z = 0) from the first extrusion on (the column in the bore would hit the bed)")
    if not g.route.stations:
        raise InputError(key, sc["path"] if key == "scene.path" else sc["gcode"],
                         f"a first layer with an extruding move longer than 2 nozzle diameters = {2 * g.D:.4g} m along "
                         "the bed (the stations leave out one diameter at each end of a move)")
    dur = float(cfg["solver"]["duration"])
    if dur < g.T_ext * (1 - 1e-9):
        raise InputError("solver.duration", dur,
                         f"must be >= {g.T_ext:.6g} s, the time from the path's first extrusion to its last")


#: Keys of the straight print that a toolpath replaces (its Z sets the layers, its moves the
#: length; a block deposition has no nozzle to follow it): refused with scene.path or scene.gcode.
STRAIGHT_ONLY = ("layers", "layer_height", "path_length", "deposition", "cycle_time")


def _check_path_file(v, key):
    allowed = "must be the path of a G-code file (a relative path is relative to the config file's directory)"
    if not isinstance(v, str) or not v:
        raise make_error(key, v, allowed)
    return v


def _check_path_entries(v, key):
    if not isinstance(v, list) or not v:
        raise make_error(key, v, "must be a non-empty list of {line: ...}, {arc: ...} or {dwell: ...} entries "
                                 "(docs/toolpaths.md)")
    return v


#: Neighbour-list capacity the strand needs (`SceneSetup.max_neighbours`): the engine would size
#: the list from the neighbourhoods at t = 0, but only the column in the nozzle is active then.
NEIGHBOUR_CAPACITY = 48


class NozzlePrint(Layers):
    """State of one print case on the host: the plan, the batches, layer tags, hooks."""

    def __init__(self, cfg: dict, rng: np.random.Generator):
        g = geometry(cfg)
        self.plan = plan(g) if g.route is None else g.route  # straight passes, or along a toolpath
        self.flow = g.flow  # along a toolpath: the volume out over time (None: the flux Q while extruding)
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
        if self.flow is not None:  # when the nozzle has passed each station in each layer (NaN: never)
            self._station_times = np.nan_to_num(self.plan.station_times(g.V), nan=np.inf)

    def layers_on(self, t: float) -> int:
        """Passes (along a toolpath: layers' extrusions) begun by time t (the layer being printed counts)."""
        if self.flow is not None:
            return int(np.sum(self.plan.layer_start <= t))
        return min(self.g.layers, sum(1 for s in self.plan.segments if s.kind == "pass" and s.t0 <= t))

    # -- kinematics ---------------------------------------------------------------------
    def piston_height(self, t: float) -> float:
        """Piston core height above the tip, m."""
        if self.piston_frozen is not None:
            return self.piston_frozen
        c = self.cycle
        if self.flow is not None:  # the piston pushes out the volume the path's flow carries
            carried = self.flow.volume(t) - self.flow.volume(self.b.cycle_start[c])
            return self.cycle_top[c] - self.b.strokes[c] * carried
        return self.cycle_top[c] - self.b.speeds[c] * (t - self.b.cycle_start[c])

    def column_velocity(self, c: int, t: float) -> np.ndarray:
        """Velocity of the column (and the piston) relative to the nozzle in cycle c at time t, m/s."""
        if self.flow is not None:
            return np.array([0.0, 0.0, -self.b.strokes[c] * self.flow.rate(t)])
        return np.array([0.0, 0.0, -self.b.speeds[c]])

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
        bore = WallSpec(kind=WallKind.CYLINDER, origin=tip + np.array([0.0, 0.0, g.p_n]),
                        axis=np.array([0.0, 0.0, 1.0]), velocity=vel.copy(), radius0=0.5 * g.D + g.p_n,
                        length=self.bore_length - g.p_n, inside=True, padding=g.p_n, name="nozzle")
        piston = WallSpec(kind=WallKind.PLANE, origin=tip + np.array([0.0, 0.0, self.piston_top]),
                          axis=np.array([0.0, 0.0, -1.0]),
                          velocity=vel + self.column_velocity(0, 0.0), padding=g.p_n, name="piston")
        return [sub, bore, piston]

    # -- bookkeeping ----------------------------------------------------------------------
    def in_bore(self, x: np.ndarray, idx: np.ndarray, t: float) -> np.ndarray:
        """Fraction (0..1) of the effective spheres of particles `idx` (centres `x`) still
        inside the nozzle: the part above the tip plane, for centres within the bore radius."""
        tip, _, _ = self.plan.at(t)
        rho = np.hypot(x[:, 0] - tip[0], x[:, 1] - tip[1])
        within = (rho < 0.5 * self.g.D + self.g.p_n) & (x[:, 2] < tip[2] + self.bore_length + self.R[idx])
        return np.where(within, 1.0 - sphere_below(tip[2] - x[:, 2], self.Re[idx]), 0.0)

    def deposited_volume(self, sim) -> float:
        """Volume of concrete out of the nozzle since t = 0 (the start plug under the nozzle at
        t = 0 left out), m^3."""
        idx, x = self.active(sim)
        out = float(np.sum(self.vol[idx] * (1.0 - self.in_bore(x, idx, sim.time))))
        if self.V_dep0 is None:
            self.V_dep0 = out
        return out - self.V_dep0

    def extruded_volume(self, t: float) -> float:
        if self.flow is not None:
            return self.flow.volume(min(t, self.g.T_ext))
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
            self.deposit_time[idx[new][out]] = t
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
            v = np.tile(vel + self.column_velocity(self.cycle, now + 0.5 * sim.dt), (sl.stop - sl.start, 1))
            sim.activate(np.arange(sl.start, sl.stop), x, v)
            self.dropped()
            self.next_batch += 1
        if self.flow is not None:  # along a toolpath the flow stops and starts with the path (no freeze)
            if self.V_dep_end is None and now >= self.g.T_ext - 0.5 * sim.dt:
                self.V_dep_end = self.deposited_volume(sim)
        elif not seg.extruding and self.piston_frozen is None:
            self.piston_frozen = self.piston_height(self.g.T_ext)
            self.V_dep_end = self.deposited_volume(sim)
        piston = self.piston_height(now)
        sim.set_wall_motion(NOZZLE, tip + np.array([0.0, 0.0, self.g.p_n]), vel)
        pv = vel if self.piston_frozen is not None else vel + self.column_velocity(self.cycle, now + 0.5 * sim.dt)
        sim.set_wall_motion(PISTON, tip + np.array([0.0, 0.0, piston]), pv)
        # a pass (a layer's extrusion) just ended: remember its tops (for the height loss of lower layers)
        for k in self._layers_just_laid(now, sim.dt):
            sim.later(lambda world, k=k: self.record_tops(world, k, now))

    def _layers_just_laid(self, now: float, dt: float) -> list[int]:
        """Layers whose pass (along a toolpath: whose last extruding segment) ended at this stop."""
        if self.flow is not None:
            ends = self.plan.layer_end
            return [k for k in range(len(ends)) if k not in self.tops_done and
                    ends[k] <= now + 0.5 * dt and now - ends[k] < 2 * dt + 1e-12]
        idx = self.plan.index(now + 0.5 * dt)
        if idx > 0:
            prev = self.plan.segments[idx - 1]
            if prev.kind == "pass" and prev.layer not in self.tops_done and now - prev.t1 < 2 * dt + 1e-12:
                return [prev.layer]
        return []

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
        """(layer, station) pairs the nozzle has passed by at least one diameter (along a
        toolpath: by half a slab and one diameter, or whose layer has ended)."""
        out = []
        g = self.g
        if self.flow is not None:
            passed = self._station_times
            ended = self.plan.layer_end <= t
            return [(k, s) for k in range(g.layers) for s in range(len(g.stations))
                    if ended[k] or passed[k, s] <= t]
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
            "deposited_volume_t": (self.deposited_volume(sim), "m3",
                                   "volume of concrete out of the nozzle since t = 0"),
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
        V_ext = g.Q * T if self.flow is None else self.flow.volume(T)
        metrics["deposited_volume"] = Quantity(V_dep, "m3",
                                               "volume of concrete out of the nozzle at the end of extrusion")
        metrics["extruded_volume"] = Quantity(V_ext, "m3", "extrusion flux times extrusion time")
        metrics["mass_residual"] = Quantity(
            abs(V_dep - V_ext) / V_ext if V_ext > 0 else float("nan"), "1",
            "mass-conservation residual |V_deposited - Q T| / (Q T) at the end of extrusion T (startup, batch "
            "granularity and material held back in the nozzle)")
        return metrics

    def _outside_count(self, sim) -> int:
        _, x = self.active(sim)
        tip, _, _ = self.plan.at(sim.time)
        rho = np.hypot(x[:, 0] - tip[0], x[:, 1] - tip[1])
        s = x[:, 2] - tip[2]
        return int(np.sum((rho > 0.5 * self.g.D + self.g.p_n) & (s > 0) & (s < self.bore_length)))

    def setup(self) -> SceneSetup:
        """The case's `SceneSetup`, its hooks this object's methods."""
        cfg = self.cfg
        g, b = self.g, self.b
        n = self.n
        # parking: a line far below the substrate, spaced by more than two outer diameters
        R_out = g.r_max + g.h
        x = np.zeros((n, 3))
        x[:, 0] = np.arange(n) * 2.5 * R_out
        x[:, 2] = -1.0 - 10 * R_out
        v = np.zeros((n, 3))
        active = np.zeros(n, bool)
        tip, vel, _ = self.plan.at(0.0)
        # prefill: the bore full up to the piston, moving with the nozzle and the piston
        for k in range(b.n_prefill):
            piston = self.piston_top - (b.n_prefill - 1 - k) * b.s_z
            xk, sl = self.batch_positions(k, tip, piston)
            x[sl] = xk
            v[sl] = vel + self.column_velocity(0, 0.0)
            active[sl] = True
        walls = self.walls()
        margin = g.D + g.W_st
        if self.flow is None:
            z_top = g.layers * g.t + g.D + self.bore_length + g.D
            bounds = (np.array([-margin, -margin, -(g.p_s + R_out)]), np.array([g.Lp + margin, margin, z_top]))
        else:  # around the whole path (arcs sampled at their stops), as high as it goes plus the bore
            reach = self.plan.path.position(np.linspace(0.0, self.plan.path.duration, 4 * len(self.plan.stops) + 1))
            reach = np.concatenate([reach, self.plan.path.position(self.plan.stops)])
            lo, hi = reach.min(0), reach.max(0)
            bounds = (np.array([lo[0] - margin, lo[1] - margin, -(g.p_s + R_out)]),
                      np.array([hi[0] + margin, hi[1] + margin, hi[2] + self.bore_length + g.D]))
        events = sorted({0.0, *b.times.tolist(), *self.plan.boundaries})
        setup = SceneSetup(
            x=x, aggregate_radius=b.r.copy(), mortar_thickness=np.full(n, g.h), density=b.rho_s, v=v, active=active,
            walls=walls, needs=Needs(spin=spins(cfg), orientation=spins(cfg) and "q" in cfg["output"]["fields"],
                                     hard_contacts=True, insertion=True),
            bounds=bounds, events=events, on_event=self.on_event, event_queries=self.event_queries,
            measure=self.measure, finish=self.finish, particle_data=self.particle_data,
            max_neighbours=NEIGHBOUR_CAPACITY,
        )
        setup.scene = self  # for tests and scripts
        return setup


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
        self.deposit_time[sl] = sim.time
        self.next_layer = k + 1
        now = sim.time
        sim.later(lambda world: self.record_tops(world, k, now))

    def walls(self) -> list[WallSpec]:
        return [substrate(self.g, self.cfg)]

    def measure(self, sim) -> dict:
        return self.layer_series(sim)

    def finish(self, sim):
        return self.layer_metrics(sim)  # a block deposition places the volume exactly: no mass residual

    def setup(self) -> SceneSetup:
        """The case's `SceneSetup`, its hooks this object's methods."""
        cfg = self.cfg
        g, n = self.g, self.n
        R_out = g.r_max + g.h
        x = np.zeros((n, 3))  # parked on a line far below the substrate until placed
        x[:, 0] = np.arange(n) * 2.5 * R_out
        x[:, 2] = -1.0 - 10 * R_out
        # room for a wall that spreads as it collapses: its whole volume one particle thick
        margin = g.D + g.W_st + g.layers * g.A_th * g.Lp / (2.0 * g.Re_max * g.Lp)
        bounds = (np.array([-margin, -margin, -(g.p_s + R_out)]),
                  np.array([g.Lp + margin, margin, (g.layers + 2) * g.t + g.D]))
        setup = SceneSetup(
            x=x, aggregate_radius=self.b.r.copy(), mortar_thickness=np.full(n, g.h), density=self.b.rho_s,
            v=np.zeros((n, 3)), active=np.zeros(n, bool), walls=self.walls(),
            needs=Needs(spin=spins(cfg), orientation=spins(cfg) and "q" in cfg["output"]["fields"], hard_contacts=True,
                        insertion=True),
            bounds=bounds, events=[k * g.T_cycle for k in range(g.layers)], on_event=self.on_event,
            event_queries=self.event_queries,
            measure=self.measure, finish=self.finish, particle_data=self.particle_data,
            max_neighbours=NEIGHBOUR_CAPACITY,
        )
        setup.scene = self  # for tests and scripts
        return setup


def substrate(g: Geometry, cfg: dict) -> WallSpec:
    """The rough substrate: a padded plane whose material surface is z = 0 (`SUBSTRATE_GRIP`)."""
    return WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, 0.0, -g.p_s]), axis=np.array([0.0, 0.0, 1.0]),
                    padding=g.p_s, name="substrate", material=substrate_material(cfg))


def substrate_material(cfg: dict) -> dict:
    """The substrate's material overrides: `SUBSTRATE_GRIP` times the mortar's yield stress."""
    return {"tau0": SUBSTRATE_GRIP * MaterialParams.from_config(cfg["material"]).tau0} if SUBSTRATE_GRIP != 1 else {}


def build(cfg: dict, rng: np.random.Generator) -> SceneSetup:
    case = BlockPrint(cfg, rng) if cfg["scene"].get("deposition", "nozzle") == "block" else NozzlePrint(cfg, rng)
    return case.setup()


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
        # a toolpath instead of the straight passes (docs/toolpaths.md); absent unless given
        "path": custom(OPTIONAL, _check_path_entries, "must be a list of path entries", "", "toolpath",
                       "lines, arcs and dwells in m and m/s; entries without a speed at nozzle_speed"),
        "gcode": custom(OPTIONAL, _check_path_file, "must be the path of a G-code file", "", "G-code file",
                        "G-code as slicers write it; a relative path is relative to the config file's directory"),
        "e_volume": num(OPTIONAL, "m3", "volume per unit of E", gt=0,
                        doc="m3 of concrete per unit of E as the G-code file writes it; needed when it gives E values"),
    }
    convergence_metric = "strand_width"
    summary_metrics = ("strand_width", "strand_height", "area_ratio")

    @classmethod
    def resolve_keys(cls, given: dict, resolved: dict) -> dict:
        """A toolpath replaces the straight print's layers, layer height and length: those keys
        (`STRAIGHT_ONLY`) given with it, and a toolpath's two sources together, are refused;
        `e_volume` goes with a G-code file only. With a toolpath they are left out of the
        resolved config (the path derives them)."""
        if "path" in given and "gcode" in given:
            raise make_error("scene.gcode", given["gcode"], "not with scene.path: one toolpath, scene.path or "
                                                            "scene.gcode")
        source = "path" if "path" in given else "gcode" if "gcode" in given else None
        for name in STRAIGHT_ONLY:
            if source and name in given:
                raise make_error(f"scene.{name}", given[name],
                                 f"left out with scene.{source}: the toolpath sets it (layers and their thickness "
                                 "follow from its Z, the length from its moves; a block deposition has no nozzle)")
        if "e_volume" in given and source != "gcode":
            raise make_error("scene.e_volume", given["e_volume"],
                             "only with scene.gcode (a scene.path entry gives its volume in m3 as volume:)")
        if source is None:
            return resolved
        return {k: v for k, v in resolved.items() if k not in STRAIGHT_ONLY}

    @classmethod
    def check_keys(cls, cfg: dict) -> None:
        sc = cfg["scene"]
        if path_key(sc) is not None:
            if sc.get("e_volume") is not None and not _gives_e(sc):
                raise make_error("scene.e_volume", sc["e_volume"],
                                 f"left out: {sc['gcode']} gives no E values (every G1/G2/G3 extrudes at the pump's "
                                 "rate, scene.extrusion_speed)")
            return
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
    def step_walls(cls, cfg: dict) -> list[tuple[float, dict]]:
        g = geometry(cfg)
        walls = [(g.p_s, substrate_material(cfg))]
        if cfg["scene"].get("deposition", "nozzle") == "nozzle":
            walls.append((g.p_n, {}))  # the bore and the piston
        return walls

    @classmethod
    def imposed_speeds(cls, cfg: dict, data, mortar_thickness: float) -> list[tuple[str, float, str]]:
        sc = cfg["scene"]
        if path_key(sc) is not None:  # the fastest move of the path, and the fastest column in the bore
            g = geometry(cfg)
            bore = math.pi * g.D * g.D / 4.0
            return [(path_key(sc), max(s.speed for s in g.route.path.segments if s.length > 0), "wall"),
                    ("scene.extrusion_speed" if g.flow.rates.max() <= g.Q * (1 + 1e-12) else "scene.e_volume",
                     float(g.flow.rates.max() / bore), "wall")]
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
