"""Run the cases of a sweep config on a GPU host that has Warp but not netCDF4/xarray: each
case through `warpdfc.run.simulation.run_case` in its own process (cases in parallel share the GPU),
printing one table row per case and writing all rows as JSON. The lead's GPU runs of process
studies (particle-size convergence, buildability maps) use it; at home, `warpdfc run` does the
same with netCDF output.

    python benchmarks/gpu_sweep.py configs/convergence-print-size-gpu.yaml --device cuda \\
        --processes 5 --json $OUT/size.json [--only 0,1,2] [--set solver.duration=0.5]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _run(args):
    index, params, config, device = args
    from warpdfc.errors import CaseFailure
    from warpdfc import run_case

    t0 = time.perf_counter()
    try:
        res = run_case(config, device=device)
    except CaseFailure as failure:
        return {"index": index, "params": params, "status": f"failed: {failure}", "elapsed": time.perf_counter() - t0}
    return {"index": index, "params": params, "status": "ok", "n_particles": res.n_particles, "steps": res.steps,
            "dt": res.dt, "wall_time": res.wall_time, "elapsed": time.perf_counter() - t0,
            "metrics": {k: [float(q.value), q.units] for k, q in res.metrics.items()
                        if isinstance(q.value, (int, float)) or getattr(q.value, "ndim", 1) == 0}}


def main(argv=None) -> int:
    from warpdfc import load_config
    from warpdfc import expand_sweep

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config")
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--processes", type=int, default=1)
    ap.add_argument("--only", default=None, help="comma-separated case indices (default: all)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    cfg = load_config(args.config, args.set)
    cases = expand_sweep(cfg)
    picked = range(len(cases)) if args.only is None else [int(k) for k in args.only.split(",")]
    jobs = [(k, cases[k].params, cases[k].config, args.device) for k in picked]
    t0 = time.perf_counter()
    if args.processes > 1:
        with mp.get_context("spawn").Pool(args.processes) as pool:
            rows = pool.map(_run, jobs, chunksize=1)
    else:
        rows = [_run(j) for j in jobs]
    total = time.perf_counter() - t0
    for row in rows:
        metrics = " ".join(f"{k}={v[0]:.5g}" for k, v in row.get("metrics", {}).items())
        print(f"case {row['index']} {row['params']} {row['status']} n={row.get('n_particles')} "
              f"steps={row.get('steps')} wall={row.get('wall_time', float('nan')):.1f}s {metrics}", flush=True)
    print(f"all cases: {total:.1f} s with {args.processes} process(es)")
    if args.json:
        args.json.write_text(json.dumps({"config": args.config, "device": args.device, "total_s": total,
                                         "rows": rows}, indent=1))
    return 0 if all(r["status"] == "ok" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
