"""The normal stress of the closed `shear` cell, which the scene does not report (its plates are
velocity-controlled): the pair contacts' virial of the particles between the plates' layers in the
central window, over that region's volume (docs/rheometer.md, "Against the closed cell").

    python experiments/closed_cell_normal_stress.py configs/shear-flow-curve.yaml [--rate 10]

Runs one case of the config (its first, or the `--rate` given, with duration and interval scaled
to a strain of 3 and 0.1-strain intervals) with the engine's virial on, and prints per steady
interval and on average: P_zz (compression positive, Pa) and P_zx of the region, and the plates'
shear stress of the scene itself. Only pair contacts enter (no wall forces), so it is the stress
inside the sheared layers, away from the plates.
"""
from __future__ import annotations

import argparse
import math

import numpy as np


def main(argv=None) -> None:
    from warpdfc.config.loading import read_config
    from warpdfc.run.simulation import Simulation
    from warpdfc.scenes import registry as scenes
    from warpdfc.validation.sweep import validate_config

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--rate", type=float, default=None, help="scene.shear_rate (1/s); default the config's")
    args = ap.parse_args(argv)
    cfg = read_config(args.config, scenes=scenes.schemas())
    cfg.pop("sweep", None)
    rate = float(args.rate if args.rate is not None else cfg["scene"].get("shear_rate", 10.0))
    cfg["scene"]["shear_rate"] = rate
    cfg["solver"]["duration"] = 3.0 / rate
    cfg["output"]["interval"] = 0.1 / rate
    cfg = validate_config(cfg)
    setup = scenes.build(cfg)
    setup.needs.virial = True
    sc = cfg["scene"]
    r, h = float(cfg["material"]["aggregate_radius"]), float(cfg["material"]["mortar_thickness"])
    gap = float(sc["gap"])
    padding = h if sc["plate_padding"] is None else float(sc["plate_padding"])
    z_mid = 0.5 * gap + r + 0.5 * h + padding  # the layers lie from p + r + h/2 to that + gap
    layers = max(2, int(round(gap / ((2.0 * r + h) / math.sqrt(2.0)))) + 1)
    half_window = 0.5 * float(sc["central_fraction"]) * float(sc["length"])
    half_inner = 0.5 * gap - 0.5 * gap / (layers - 1)  # the layers strictly between the plates' layers
    volume = 2.0 * half_window * float(sc["width"]) * 2.0 * half_inner
    records, last = [], {}
    scene_measure = setup.measure

    def measure(world):
        out = scene_measure(world)
        t, x = world.time, world.positions()
        virial = world.contact_virial()
        if last and t > last["t"]:
            sel = (np.abs(last["x"][:, 0]) <= half_window) & (np.abs(last["x"][:, 2] - z_mid) < half_inner)
            P = (virial[sel] - last["virial"][sel]).sum(axis=0) / ((t - last["t"]) * volume)
            records.append((rate * last["t"], P[2, 2], -P[2, 0], out["plate_stress"][0], int(sel.sum())))
        last.update(t=t, x=x.copy(), virial=virial)
        return out

    setup.measure = measure
    setup.measure_reads = tuple(setup.measure_reads) + ("virial",)
    result = Simulation(cfg, setup=setup, device="cpu").run()
    steady = [r for r in records if r[0] >= float(sc["steady_strain"]) - 1e-9]
    print("strain  P_zz(Pa)  sigma_zx(Pa)  plate_stress(Pa)  particles")
    for r in steady:
        print(f"{r[0]:6.2f} {r[1]:9.1f} {r[2]:12.1f} {r[3]:16.1f} {r[4]:10d}")
    arr = np.array([r[1:4] for r in steady])
    sem = arr.std(axis=0, ddof=1) / math.sqrt(len(arr))
    print(f"rate {rate:g} 1/s: P_zz {arr[:, 0].mean():.1f} +- {sem[0]:.1f} Pa, region sigma_zx {arr[:, 1].mean():.1f} "
          f"+- {sem[1]:.1f} Pa, plates {arr[:, 2].mean():.1f} +- {sem[2]:.1f} Pa "
          f"(scene shear_stress {result.metrics['shear_stress'].value:.1f} Pa), region {volume:.3g} m3")


if __name__ == "__main__":
    main()
