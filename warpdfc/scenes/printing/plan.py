"""The print's geometry and plan: the dimensions of a case (`Geometry`, from the config) and the
nozzle's path (`Plan`: segments of constant velocity, the layers' passes and the rises between them;
along a toolpath, `route.PathPlan`). SI."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.printing.route import Flow, PathPlan, followed_path, path_key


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
    route: PathPlan | None = None  # along a toolpath (scene.path, scene.gcode): its plan; None: straight passes
    flow: Flow | None = None  # along a toolpath: the volume out of the nozzle over time

    @property
    def Re_max(self) -> float:
        return self.r_max + 0.5 * self.h

    @property
    def rho_max(self) -> float:
        """Largest radial position of an inserted centre: zero stress with the bore wall."""
        return 0.5 * self.D - self.Re_max


def geometry(cfg: dict) -> Geometry:
    sc, mat = cfg["scene"], MaterialParams.from_config(cfg["material"])
    if path_key(sc) is not None:
        return path_geometry(sc, mat)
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
        segs.append(Segment(t0, t0 + g.T_pass, np.array([x0, 0.0, z]), np.array([direction * g.V, 0, 0]), k, True,
                            "pass"))
        t0 += g.T_pass
        if k < g.layers - 1:
            x1 = g.Lp if direction > 0 else 0.0
            segs.append(Segment(t0, t0 + g.T_rise, np.array([x1, 0.0, z]), np.array([0, 0, g.V]), k, True, "rise"))
            t0 += g.T_rise
    last = segs[-1]
    p_end = last.p0 + last.vel * (last.t1 - last.t0)
    segs.append(Segment(t0, t0 + g.T_lift, p_end, np.array([0, 0, g.V]), g.layers - 1, False, "lift"))
    segs.append(Segment(t0 + g.T_lift, math.inf, p_end + np.array([0, 0, g.D]), np.zeros(3), g.layers - 1, False,
                        "rest"))
    return Plan(segs)


def path_geometry(sc: dict, mat: MaterialParams) -> Geometry:
    """The geometry of a print along a toolpath (docs/toolpaths.md, "The print scene"): the layers
    and their thickness follow from Z, the strand's area from the flow over the extruded length,
    the stations lie on the first layer's extruding segments."""
    path = followed_path(sc)
    D, U = float(sc["nozzle_diameter"]), float(sc["extrusion_speed"])
    h = mat.mortar_thickness
    p_s = h if sc.get("substrate_padding") is None else float(sc["substrate_padding"])
    p_n = h if sc.get("nozzle_padding") is None else float(sc["nozzle_padding"])
    r_min, r_max = mat.aggregate_radius.smallest, mat.aggregate_radius.largest
    Q = U * math.pi * D * D / 4.0
    flow = Flow(path, Q)
    route = PathPlan(path, p_n, int(sc["stations"]), D)
    extruding = [k for k, s in enumerate(path.segments) if s.extrudes]
    T_extruding = float(sum(path.segments[k].duration for k in extruding))
    V = path.extruded_length / T_extruding  # the mean speed of the extruding moves
    A_th = flow.total / path.extruded_length
    t = path.layers[0].thickness  # the bottom layer's: the buildability criteria measure it
    layer0 = [k for k in path.layers[0].segments if path.segments[k].extrudes]
    T_ext = route.extrusion_end
    starts = route.layer_start
    T_cycle = float(np.mean(np.diff(starts))) if len(starts) > 1 else T_ext
    return Geometry(D=D, V=V, U=U, t=t, layers=len(path.layers), Lp=float(sum(path.segments[k].length for k in layer0)),
                    p_s=p_s, p_n=p_n, r_min=r_min, r_max=r_max, h=h, a=2.0 * r_max + h, Q=Q, A_th=A_th,
                    W_st=A_th / t + t * (1.0 - math.pi / 4.0), stations=np.array([st.s for st in route.stations]),
                    slab=route.slab, T_pass=float(route.layer_end[0] - route.layer_start[0]), T_rise=0.0,
                    T_ext=T_ext, T_lift=0.0, deposition="nozzle", T_cycle=T_cycle, T_print=T_ext, route=route,
                    flow=flow)
