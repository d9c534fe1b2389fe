"""Galileo-class benchmark at increasing size: DOFs, time per stage and peak memory.

    python benchmarks/galileo_scaling.py                 # small, medium, large
    python benchmarks/galileo_scaling.py --sizes small medium

Each size runs ``epa galileo --size S`` in its own process (so the peak resident memory is that
run's alone) and reads the stage timings back from its ``summary.json``. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(size: str, out: Path, extra: list[str]) -> dict:
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "reduction.cli", "galileo", "--size", size, "--out", str(out),
           *extra]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak_kb = after.ru_maxrss
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    s = json.loads((out / "summary.json").read_text())
    own = s["own"]
    per = own["timings_s"]["per_configuration"]
    stage = lambda k: sum(p.get(k, 0.0) for p in per)  # noqa: E731
    return {
        "size": size, "dofs": own["results"][0]["full"]["dofs"],
        "components": s["components"], "wall_s": wall,
        "peak_gib": max(peak_kb, before.ru_maxrss) / 2**20, "cpu_s": cpu,
        "factorisation_s": stage("factorisation"), "warm_start_s": stage("warm_start"),
        "build_s": s["timings_s"].get("build_s", 0.0),
        "assembly_s": stage("assembly"), "eigensolve_s": stage("eigensolve"),
        "statics_s": stage("statics"), "zeros_s": stage("zeros"),
        "configurations": len(per),
        "reduce_s": sum(v for k, v in own["timings_s"].items() if k.startswith("reduce_")),
        "compare_s": own["timings_s"].get("compare", 0.0),
        "responses_s": own["timings_s"].get("responses", 0.0),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["small", "medium", "large"])
    ap.add_argument("--out", default=None, help="keep the outputs under this folder")
    ap.add_argument("--no-paper-variant", action="store_true",
                    help="skip the second (paper-variant) study")
    ap.add_argument("--workers", type=int, default=None,
                    help="run the configurations on a local Dask cluster of this many workers")
    args = ap.parse_args(argv)
    base = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="galileo-scaling-"))
    extra = ["--no-paper-variant"] if args.no_paper_variant else []
    if args.workers:
        extra += ["--workers", str(args.workers)]
    rows = []
    base.mkdir(parents=True, exist_ok=True)
    print("| size | DOFs | configs | build | factorisation | warm start | assembly | eigensolve | "
          "statics | zeros | reduce | compare | responses | wall | process CPU | peak GiB |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for size in args.sizes:
        r = run(size, base / size, extra)
        rows.append(r)
        print(f"| {r['size']} | {r['dofs']} | {r['configurations']} | {r['build_s']:.1f} | "
              f"{r['factorisation_s']:.1f} | {r['warm_start_s']:.1f} | "
              f"{r['assembly_s']:.1f} | {r['eigensolve_s']:.1f} | {r['statics_s']:.1f} | "
              f"{r['zeros_s']:.1f} | {r['reduce_s']:.1f} | {r['compare_s']:.1f} | "
              f"{r['responses_s']:.1f} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
              f"{r['peak_gib']:.2f} |", flush=True)
    (base / "scaling.json").write_text(json.dumps(rows, indent=1))
    print(f"\n(times in seconds, summed over configurations: on two sweep streams two run at "
          f"once, so the sums may exceed the wall time; outputs in {base})")


if __name__ == "__main__":
    main()
