"""Per-kernel table of an Nsight Compute CSV (benchmarks/gpu_all.sh, or an `ncu --csv` run of
gpu_bandwidth.py --profile): time, DRAM bytes and bandwidth, L2 bytes, SM throughput, active
warps and registers a thread; each kernel's median over its launches, then every launch.
A metric the run did not collect prints as `-`.

    python benchmarks/ncu_summary.py OUT/ncu.csv"""
from __future__ import annotations

import collections
import csv
import io
import statistics
import sys

COLUMNS = [  # (header, metric, scale)
    ("time_us", "gpu__time_duration.sum", 1e-3),
    ("dram_read_MB", "dram__bytes_read.sum", 1e-6),
    ("dram_write_MB", "dram__bytes_write.sum", 1e-6),
    ("dram_pct_peak", "dram__throughput.avg.pct_of_peak_sustained_elapsed", 1.0),
    ("l2_MB", "lts__t_bytes.sum", 1e-6),
    ("sm_pct", "sm__throughput.avg.pct_of_peak_sustained_elapsed", 1.0),
    ("warps_active_pct", "sm__warps_active.avg.pct_of_peak_sustained_active", 1.0),
    ("registers", "launch__registers_per_thread", 1.0),
]


def read(path: str) -> dict:
    """{(launch id, kernel name): {metric: value}} in launch order."""
    text = open(path, encoding="utf-8").read()
    rows = csv.DictReader(io.StringIO(text[text.index('"ID"'):]))  # skip ncu's warnings
    kernels: dict = collections.OrderedDict()
    for r in rows:
        name = r["Kernel Name"].split("__locals__")[-1].split("_cuda_kernel")[0]
        kernels.setdefault((int(r["ID"]), name), {})[r["Metric Name"]] = float(r["Metric Value"].replace(",", ""))
    return kernels


def row(label: str, m: dict) -> str:
    cells = [f"{m[k] * s:.1f}" if k in m else "-" for _, k, s in COLUMNS]
    t, rd, wr = (m.get(k) for k in ("gpu__time_duration.sum", "dram__bytes_read.sum", "dram__bytes_write.sum"))
    bw = f"{(rd + wr) / (t * 1e-9) / 1e12:.2f}" if None not in (t, rd, wr) else "-"
    return " ".join([label, *cells[:3], bw, *cells[3:]])


def main(path: str) -> None:
    kernels = read(path)
    header = "kernel launches " + " ".join(h for h, _, _ in COLUMNS[:3]) + " dram_TB_s " + \
        " ".join(h for h, _, _ in COLUMNS[3:])
    print("median over each kernel's launches:")
    print(header)
    by_name: dict = collections.OrderedDict()
    for (_, name), m in kernels.items():
        by_name.setdefault(name, []).append(m)
    for name, runs in by_name.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if all(k in r for r in runs)}
        print(row(f"{name} {len(runs)}", med))
    print("every launch:")
    print("id " + header.replace(" launches", ""))
    for (i, name), m in kernels.items():
        print(row(f"{i} {name}", m))


if __name__ == "__main__":
    main(sys.argv[1])
