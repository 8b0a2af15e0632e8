"""Per-kernel table of an Nsight Compute CSV written by benchmarks/gpu_all.sh:
time, DRAM bytes and bandwidth, L2 bytes, SM throughput and active warps.

    python benchmarks/ncu_summary.py OUT/ncu.csv"""
from __future__ import annotations

import collections
import csv
import io
import sys


def main(path: str) -> None:
    text = open(path, encoding="utf-8").read()
    rows = csv.DictReader(io.StringIO(text[text.index('"ID"'):]))  # skip ncu's warnings
    kernels: dict = collections.OrderedDict()
    for r in rows:
        name = r["Kernel Name"].split("__locals__")[-1].split("_cuda_kernel")[0]
        kernels.setdefault((int(r["ID"]), name), {})[r["Metric Name"]] = float(r["Metric Value"].replace(",", ""))
    print("id kernel time_us dram_read_MB dram_write_MB dram_TB_s dram_pct_peak l2_MB l2_TB_s sm_pct warps_active_pct")
    for (i, name), m in kernels.items():
        t = m["gpu__time_duration.sum"] * 1e-9
        rd, wr, l2 = m["dram__bytes_read.sum"], m["dram__bytes_write.sum"], m["lts__t_bytes.sum"]
        print(f"{i} {name} {t * 1e6:.1f} {rd / 1e6:.1f} {wr / 1e6:.1f} {(rd + wr) / t / 1e12:.2f} "
              f"{m['dram__throughput.avg.pct_of_peak_sustained_elapsed']:.1f} {l2 / 1e6:.1f} {l2 / t / 1e12:.2f} "
              f"{m['sm__throughput.avg.pct_of_peak_sustained_elapsed']:.1f} "
              f"{m['sm__warps_active.avg.pct_of_peak_sustained_active']:.1f}")


if __name__ == "__main__":
    main(sys.argv[1])
