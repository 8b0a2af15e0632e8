"""The extreme-input matrix: run (or see refused) every config in ``tests/extreme/`` and tabulate.

    python tests/extreme/matrix.py                        # every config, print the table
    python tests/extreme/matrix.py e_na_1e11.yaml ...     # some of them
    python tests/extreme/matrix.py --write docs/stability.md   # regenerate the doc's table
    python tests/extreme/matrix.py --no-limits overlap_aggregate.yaml  # what a refused one would do

Each config's header comment says what it is (the first line) and what must happen
(``# expect: runs`` or ``# expect: refused <key>``). A config is

- **refused** when loading it (config validation, which calls ``warpdfc/limits.py``) raises
  `InputError`; the outcome's message is the CLI's one ``error:`` line;
- **run** otherwise, on the CPU, with the engine's run-time guard checked (and the state sampled)
  every `sample_steps` steps instead of every ``GUARD_STEPS``, and then judged:

  * finite: no NaN/Inf (the guard would stop the case first: a ``CaseFailure`` is an outcome
    ``failed``);
  * no particle escaping: none left the scene's domain (guard) nor crossed a plane's or box's
    core surface to its far side;
  * bounded kinetic energy: at every sample ``KE(t) <= budget(t)``, the most energy physics can
    have handed to motion (below), so ``KE/budget <= 1``;
  * no aggregate interpenetration deeper than `MAX_INTERPENETRATION` of the smaller aggregate
    radius, pair (``r_i + r_j - L``) or wall (``r - d``, d the centre's distance to the core
    surface), at the end (the final positions) and at every sample.

The energy budget uses no energy bookkeeping of the engine except the work of moving walls:
``budget = sum of KE when first seen + releasable elastic energy of the contacts a particle had
when first seen + the well depth of every contact made since and still held + work of gravity
+ work of the walls``; the elastic energies are integrals of the model page's normal law
(``A(L) s_N(L)``, Gauss-Legendre on each smooth piece) from the contact's zero-stress distance.
Viscous and shear dissipation only lower the kinetic energy, so a scheme that does not create
energy keeps ``KE <= budget``. Particles inserted during a run (print) are "first seen" at the
first sample after their insertion.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: Deepest aggregate interpenetration a run may show, fraction of the smaller aggregate radius.
MAX_INTERPENETRATION = 0.1
#: At most this many samples a run (the sampling interval grows with the steps).
MAX_SAMPLES = 2000
GAUSS = np.polynomial.legendre.leggauss(24)


# ----------------------------------------------------------------------------- the normal law


def _stress(eps, eps_a, E_Nm, E_Na, sigma_t):
    s = E_Nm * eps
    if sigma_t is not None:
        s = np.where(eps >= 0, np.minimum(s, sigma_t), s)
    return np.where(eps < eps_a, E_Nm * eps_a + E_Na * (eps - eps_a), s)


def pair_force(L, ri, rj, hi, hj, mat):
    """Elastic normal force ``A s_N`` (N, positive = tension) of pairs at distance `L`."""
    Ri, Rj = ri + hi, rj + hj
    L0 = Ri + Rj - 0.5 * (hi + hj)
    a = (Ri * Ri - Rj * Rj + L * L) / (2 * L)
    A = np.pi * np.maximum(Ri * Ri - a * a, 0.0)
    s = _stress(np.log(L / L0), np.log((ri + rj) / L0), mat["E_Nm"], mat["E_Na"], mat["sigma_t"])
    return np.where(L < Ri + Rj, A * s, 0.0)


def wall_force(L, r, h, p, mat):
    """Elastic normal force ``A s_N`` (N, positive = tension) of wall contacts at distance `L`."""
    R = r + h
    L0 = r + 0.5 * h + p
    a = L - p
    A = np.where(a < 0, np.pi * R * R, np.pi * np.maximum(R * R - a * a, 0.0))
    s = _stress(np.log(L / L0), np.log(r / L0), mat["E_Nm"], mat["E_Na"], mat["sigma_t"])
    return np.where(L < R + p, A * s, 0.0)


def _integral(force, lo, hi, breaks, *args):
    """``int_lo^hi force(L) dL`` per element, Gauss-Legendre on the smooth pieces between the
    sorted `breaks` (each an array like `lo`)."""
    pts = [lo] + [np.clip(b, lo, hi) for b in breaks] + [hi]
    pts = np.sort(np.stack(pts), axis=0)
    x, w = GAUSS
    total = np.zeros_like(lo)
    for a, b in zip(pts[:-1], pts[1:]):
        half = 0.5 * (b - a)
        mid = 0.5 * (a + b)
        for xk, wk in zip(x, w):
            total = total + wk * half * force(mid + half * xk, *args)
    return total


def _cap_distance(L0, mat):
    if mat["sigma_t"] is None:
        return L0
    return L0 * math.e ** (mat["sigma_t"] / mat["E_Nm"])


def pair_energy(L, ri, rj, hi, hj, mat):
    """(releasable elastic energy at distance L, well depth) of pairs, J: the potential above its
    minimum at the zero-stress distance L0, and the potential at separation above it."""
    Ri, Rj = ri + hi, rj + hj
    L0 = Ri + Rj - 0.5 * (hi + hj)
    Lc = Ri + Rj
    breaks = [ri + rj, _cap_distance(L0, mat) + 0 * L0, L0]
    lo, hi_ = np.minimum(L, L0), np.maximum(np.minimum(L, Lc), L0)
    # dU/dL = A s_N: positive above L0 (tension), negative below (compression)
    e = np.abs(_integral(pair_force, lo, hi_, breaks, ri, rj, hi, hj, mat))
    well = _integral(pair_force, L0, Lc, breaks, ri, rj, hi, hj, mat)
    return e, well


def wall_energy(L, r, h, p, mat):
    """(releasable elastic energy, well depth) of wall contacts at distance L, J."""
    L0 = r + 0.5 * h + p
    Lc = r + h + p
    breaks = [r + 0 * L, _cap_distance(L0, mat) + 0 * L, p + 0 * L]
    lo, hi_ = np.minimum(L, L0), np.maximum(np.minimum(L, Lc), L0)
    e = np.abs(_integral(wall_force, lo, hi_, breaks, r, h, p, mat))
    well = _integral(wall_force, L0, Lc, breaks, r, h, p, mat)
    return e, well


# ----------------------------------------------------------------------------- one run


@dataclass
class Outcome:
    name: str
    description: str
    parameters: str
    expect: str
    outcome: str = ""          # "runs", "refused", "failed"
    message: str = ""
    dt: float = math.nan
    steps: int = 0
    n_particles: int = 0
    ke_max: float = math.nan
    ke_ratio: float = math.nan  # max over samples of KE / budget
    penetration: float = math.nan  # max over samples and the end, fraction of the smaller r
    penetration_end: float = math.nan
    escaped: int = 0
    samples: int = 0
    wall_time: float = math.nan
    problems: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """The outcome is the expected one and a run meets every criterion."""
        kind = self.expect.split()[0]
        if kind != self.outcome:
            return False
        if kind == "refused":
            keys = self.expect.split()[1:]
            return all(k in self.message for k in keys) and self.message.startswith("error: ")
        return not self.problems


def header(path: Path) -> tuple[str, str]:
    """(description, expect) from a config's leading comment lines."""
    desc, expect = "", ""
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if text.startswith("expect:"):
            expect = text[len("expect:"):].strip()
        elif not desc and text:
            desc = text
    return desc, expect


def parameters(cfg: dict) -> str:
    """The matrix's axes for one resolved config, compactly."""
    from warpdfc.config.keys import aggregate_radius_range

    m, s, sc = cfg["material"], cfg["solver"], cfg["scene"]
    lo, hi = aggregate_radius_range(m)
    r = f"r={lo * 1e3:g}mm" if lo == hi else f"r={lo * 1e3:g}-{hi * 1e3:g}mm"
    h = float(m["mortar_thickness"])
    parts = [sc["kind"], f"E_Na={m['E_Na']:.0e}", f"E_Nm={m['E_Nm']:.0e}", f"eta={m['eta_inf']:g}",
             f"tau0={m['tau0']:g}", f"n={m['n']:g}", r, f"h/r={h / lo:.3g}"]
    if s["viscous"] != "explicit":
        parts.append(f"viscous={s['viscous']}")
    if s["integrator"] != "symplectic_euler":
        parts.append(s["integrator"])
    if s["dt"] != "auto":
        parts.append(f"dt={s['dt']:g}")
    for w in sc.get("walls") or []:
        v = np.linalg.norm(w.get("velocity") or [0, 0, 0])
        if v > 0:
            parts.append(f"wall {v:g} m/s")
    if sc["kind"] == "print":
        parts.append(f"nozzle {sc['nozzle_speed']:g} m/s")
    return ", ".join(parts).replace("e+0", "e").replace("e-0", "e-")


class Monitor:
    """Samples a single-world `Simulation`: kinetic energy against its budget, interpenetration,
    particles behind walls."""

    def __init__(self, sim):
        self.sim = sim
        self.world = sim.worlds[0]
        mat = sim.configs[0]["material"]
        self.mat = {k: (None if mat[k] is None else float(mat[k])) for k in ("E_Nm", "E_Na", "sigma_t")}
        self.wall_mats = []
        for spec in sim.model.wall_specs[0]:
            wm = dict(self.mat)
            wm.update({k: float(v) for k, v in (spec.material or {}).items() if k in wm and v is not None})
            self.wall_mats.append(wm)
        self.g = np.asarray(sim.configs[0]["solver"]["gravity"], float)
        setup = self.world.setup
        self.r = setup.aggregate_radius.astype(float)
        self.h = setup.mortar_thickness.astype(float)
        self.R = self.r + self.h
        n = len(self.r)
        self.seen = np.zeros(n, bool)
        self.x_first = np.zeros((n, 3))
        self.budget_fixed = 0.0  # KE and releasable energy when first seen
        self.initial_pairs = np.zeros(0, np.int64)  # i * n + j, i < j
        self.initial_walls: set = set()
        self._wells: dict = {}
        self.ke_max = 0.0
        self.ratio = 0.0
        self.pen = 0.0
        self.escaped = 0
        self.samples = 0

    def _walls(self):
        return self.sim.model.wall_specs[0]

    def _wall_well(self, k, r, h, p, wm) -> float:
        key = (k, float(r), float(h), p)
        if key not in self._wells:
            _, well = wall_energy(np.array([r + h + p]), np.array([r]), np.array([h]), p, wm)
            self._wells[key] = float(well[0])
        return self._wells[key]

    def _pair_well(self, ri, rj, hi, hj) -> float:
        key = (float(ri), float(rj), float(hi), float(hj))
        if key not in self._wells:
            _, well = pair_energy(np.array([ri + rj + hi]), *(np.array([v]) for v in key), self.mat)
            self._wells[key] = float(well[0])
        return self._wells[key]

    def _kinetic(self, act):
        m = self.world.masses()[act]
        v = self.world.velocities()[act]
        ke = 0.5 * m * np.sum(v * v, 1)
        if self.sim.model.features.spin:
            w = self.world.spins()[act]
            ke = ke + 0.5 * self.sim.model.inertia_np[self.world.particles][act] * np.sum(w * w, 1)
        return ke

    def sample(self) -> None:
        from warpdfc.walls.base import WallKind

        world = self.world
        act = world.active_mask()
        idx = np.flatnonzero(act)
        x = world.positions()[act]
        if not np.isfinite(x).all():
            return  # the guard reports it
        new = ~self.seen[idx]
        ke = self._kinetic(act)
        self.budget_fixed += float(ke[new].sum())
        self.x_first[idx[new]] = x[new]
        self.seen[idx[new]] = True
        # pairs
        r, h, R = self.r[idx], self.h[idx], self.R[idx]
        d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
        iu, ju = np.nonzero(np.triu(d < R[:, None] + R[None, :], 1))
        L = d[iu, ju]
        well_now = 0.0
        if len(iu):
            n = len(self.r)
            keys = idx[iu].astype(np.int64) * n + idx[ju]
            first = (new[iu] | new[ju]) & ~np.isin(keys, self.initial_pairs)
            if first.any():  # contacts a particle had when first seen: their releasable energy
                e, _ = pair_energy(L[first], r[iu][first], r[ju][first], h[iu][first], h[ju][first], self.mat)
                self.budget_fixed += float(e.sum())
                self.initial_pairs = np.union1d(self.initial_pairs, keys[first])
            held = ~np.isin(keys, self.initial_pairs)
            if held.any():  # contacts made since: at most their well depth (cached per size pair)
                well_now += float(sum(self._pair_well(a, b, c, e) for a, b, c, e in
                                      zip(r[iu][held], r[ju][held], h[iu][held], h[ju][held])))
            depth = (r[iu] + r[ju] - L) / np.minimum(r[iu], r[ju])
            self.pen = max(self.pen, float(depth.max(initial=0.0)))
        # walls
        t = self.sim.time
        for k, (spec, wm) in enumerate(zip(self._walls(), self.wall_mats)):
            if spec.kind == WallKind.CONE:
                continue  # its NumPy distance is signed by rim beyond the ends: not a contact
            dist = spec.distance(x, t)
            if spec.kind in (WallKind.PLANE, WallKind.BOX) or (spec.kind == WallKind.CYLINDER and spec.length <= 0):
                self.escaped = max(self.escaped, int(np.sum(dist < 0)))
            p = float(spec.padding)
            touching = np.flatnonzero((dist < R + p) & (dist > 0))
            if len(touching):
                first = [j for j in touching if new[j] and (int(idx[j]), k) not in self.initial_walls]
                if first:
                    e, _ = wall_energy(dist[first], r[first], h[first], p, wm)
                    self.budget_fixed += float(e.sum())
                    self.initial_walls.update((int(idx[j]), k) for j in first)
                for j in touching:
                    if (int(idx[j]), k) not in self.initial_walls:
                        well_now += self._wall_well(k, r[j], h[j], p, wm)
                depth = (r[touching] - dist[touching]) / r[touching]
                self.pen = max(self.pen, float(depth.max(initial=0.0)))
        m = world.masses()[act]
        work_gravity = float(np.sum(m * ((x - self.x_first[idx]) @ self.g)))
        energies = world.energies()
        budget = self.budget_fixed + well_now + work_gravity + energies.get("supplied", 0.0)
        total_ke = float(ke.sum())
        self.ke_max = max(self.ke_max, total_ke)
        if total_ke > 0:
            self.ratio = max(self.ratio, total_ke / budget if budget > 0 else math.inf)
        self.samples += 1


def penetration_now(sim) -> float:
    """Deepest aggregate interpenetration of the current positions, fraction of the smaller r."""
    mon = Monitor(sim)
    mon.sample()
    return mon.pen


@contextlib.contextmanager
def _limits_off():
    from warpdfc.validation import limits

    with mock.patch.object(limits, "check_limits", lambda cfg, **traits: None):
        yield


def run_config(path, *, limits: bool = True) -> Outcome:
    """Load, run and judge one matrix config on the CPU."""
    import warpdfc.run.simulation as simulation
    from warpdfc.physics.tolerances import CHUNK
    from warpdfc.validation.sweep import load_config
    from warpdfc.errors import CaseFailure, InputError

    path = Path(path)
    desc, expect = header(path)
    out = Outcome(path.stem, desc, "", expect)
    simulation.resolve_device("cpu")
    try:
        with (contextlib.nullcontext() if limits else _limits_off()):
            cfg = load_config(path, [] if limits else ["solver.check_dt=false"])
    except InputError as exc:
        out.outcome, out.message = "refused", "error: " + " ".join(str(exc).split())
        try:
            with _limits_off():
                out.parameters = parameters(load_config(path, ["solver.check_dt=false"]))
        except InputError:
            out.parameters = "(not a valid config without the limits either)"
        return out
    out.parameters = parameters(cfg)
    sim = simulation.Simulation(cfg, device="cpu")
    out.dt, out.n_particles = sim.dt, sim.model.n_particles
    every = max(CHUNK, int(math.ceil(sim.total_steps / MAX_SAMPLES / CHUNK)) * CHUNK)
    mon = Monitor(sim)
    mon.sample()
    t0 = time.perf_counter()
    try:
        with mock.patch.object(simulation, "GUARD_STEPS", every):
            sim.run(progress=lambda t, step: mon.sample())
        out.outcome = "runs"
    except CaseFailure as exc:
        out.outcome, out.message = "failed", str(exc)
    out.wall_time = time.perf_counter() - t0
    out.steps = sim.steps
    out.ke_max, out.ke_ratio, out.escaped, out.samples = mon.ke_max, mon.ratio, mon.escaped, mon.samples
    x = sim.worlds[0].positions()
    if out.outcome == "runs":
        out.penetration_end = penetration_now(sim)
        out.penetration = max(mon.pen, out.penetration_end)
        if not np.isfinite(x).all():
            out.problems.append("NaN/Inf")
        if out.escaped:
            out.problems.append(f"{out.escaped} particle(s) behind a wall")
        if not out.ke_ratio <= 1.0:
            out.problems.append(f"kinetic energy {out.ke_ratio:.3g} x its budget")
        if not out.penetration <= MAX_INTERPENETRATION:
            out.problems.append(f"interpenetration {out.penetration:.3g} r > {MAX_INTERPENETRATION} r")
    return out


def configs(names=()) -> list[Path]:
    if names:
        return [Path(n) if Path(n).exists() else HERE / n for n in names]
    return sorted(HERE.glob("*.yaml"))


# ----------------------------------------------------------------------------- the table


def markdown(outcomes: list[Outcome]) -> str:
    rows = ["| config | parameters | outcome | dt (s) | steps | max KE (J) | KE / budget | max interpenetration / r |",
            "|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        if o.outcome == "refused":
            what = "refused: `" + o.message.replace(str(ROOT) + "/", "").replace("|", "\\|") + "`"
            rows.append(f"| `{o.name}` | {o.parameters} | {what} | | | | | |")
            continue
        what = o.outcome if not o.message else f"{o.outcome}: {o.message}"
        if o.problems:
            what += " (" + "; ".join(o.problems) + ")"
        rows.append(f"| `{o.name}` | {o.parameters} | {what} | {o.dt:.3g} | {o.steps} | {o.ke_max:.3g} | "
                    f"{o.ke_ratio:.3g} | {o.penetration:.3g} |")
    return "\n".join(rows)


BEGIN, END = "<!-- matrix:begin -->", "<!-- matrix:end -->"


def write_doc(path: Path, outcomes: list[Outcome]) -> None:
    text = path.read_text()
    block = f"{BEGIN}\n{markdown(outcomes)}\n{END}"
    if BEGIN in text:
        text = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda m: block, text, flags=re.S)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("configs", nargs="*", help="configs (default: every tests/extreme/*.yaml)")
    ap.add_argument("--write", type=Path, default=None, help="replace the table in this markdown file")
    ap.add_argument("--no-limits", action="store_true",
                    help="skip warpdfc/limits.py and the dt check: run what would be refused")
    args = ap.parse_args(argv)
    outcomes = []
    for path in configs(args.configs):
        o = run_config(path, limits=not args.no_limits)
        outcomes.append(o)
        flag = "ok  " if o.passed else "FAIL"
        extra = f" KE/budget={o.ke_ratio:.3g} pen={o.penetration:.3g} steps={o.steps} wall={o.wall_time:.1f}s" \
            if o.outcome != "refused" else ""
        print(f"{flag} {o.name:<28} {o.outcome:<8} (expect {o.expect}){extra} {o.message[:200]}", flush=True)
    if args.write:
        write_doc(args.write, outcomes)
        print(f"wrote the table into {args.write}")
    return 0 if all(o.passed for o in outcomes) or args.no_limits else 1


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
