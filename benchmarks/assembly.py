"""Assembly cost of free-free shell cylinders at about 1e4, 1e5 and 1e6 DOFs.

Each size runs in its own process so that the peak resident memory (``ru_maxrss``) is that
size's own. Stages timed (those of ``add_shells`` one by one): mesh generation, geometry checks,
element matrices (:func:`shell_matrices`), ``builder.add_elements``, the assembly to CSR inside
``build()`` (6 x 6 node blocks, BSR -> CSR) and the whole ``build()``. The load average is
printed because the machine may be shared: wall times scale with it.

    python benchmarks/assembly.py            # all three sizes, markdown table
    python benchmarks/assembly.py --dofs 1e5
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

import fe
import fe.component as component
from fe import meshes
from fe.assemble import element_dofs
from fe.elements.shell import check_shell_geometry, shell_matrices

R, L, T = 0.5, 2.0, 0.01
ALU = {"E": 70e9, "nu": 0.33, "rho": 2700.0}


def grid_for(dofs: float) -> tuple[int, int]:
    """``n_circ``, ``n_len`` giving near-square cells and about ``dofs`` DOFs (6 per node)."""
    ratio = L / (2 * np.pi * R)
    n_circ = int(round(np.sqrt(dofs / 6 / ratio)))
    return n_circ, max(1, int(round(ratio * n_circ)))


def run_one(dofs: float) -> dict:
    timings = {}
    original = component.assemble_coo

    def timed_assemble(*args, **kw):
        t = time.perf_counter()
        out = original(*args, **kw)
        timings["assemble"] = time.perf_counter() - t
        return out

    component.assemble_coo = timed_assemble  # time the COO/BSR -> CSR step inside build()
    n_circ, n_len = grid_for(dofs)
    t0 = time.perf_counter()
    mesh = meshes.cylinder(R, L, n_circ, n_len)
    timings["mesh"] = time.perf_counter() - t0
    conn = mesh.cells[0].data
    b = fe.ComponentBuilder("cylinder", mesh.points, source="benchmarks/assembly.py")
    # the stages of add_shells, timed one by one
    t = time.perf_counter()
    X = b.nodes[conn]
    check_shell_geometry(X, b.source, "shell")
    timings["checks"] = time.perf_counter() - t
    t = time.perf_counter()
    Ke, Me = shell_matrices(X, thickness=T, **ALU)
    timings["element_matrices"] = time.perf_counter() - t
    t = time.perf_counter()
    b.add_elements(element_dofs(conn), Ke, Me)
    del Ke, Me
    timings["add_elements"] = time.perf_counter() - t
    t = time.perf_counter()
    c = b.build()
    timings["build"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return {"dofs": c.n, "elements": len(conn), "nnz_K": int(c.K.nnz), "timings_s": timings,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2,
            "load": os.getloadavg()[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dofs", type=float, action="append", help="target DOFs (repeatable)")
    ap.add_argument("--json", action="store_true", help="print one JSON result (used internally)")
    args = ap.parse_args()
    if args.json:
        print(json.dumps(run_one(args.dofs[0])))
        return
    rows = []
    for dofs in args.dofs or [1e4, 1e5, 1e6]:
        out = subprocess.run([sys.executable, __file__, "--json", "--dofs", str(dofs)],
                             capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print("| DOFs | elements | nnz(K) | mesh s | checks s | element matrices s | add_elements s "
          "| COO/BSR->CSR s | build() s | total s | peak RSS GB | load avg |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        t = r["timings_s"]
        print(f"| {r['dofs']:,} | {r['elements']:,} | {r['nnz_K']:,} | {t['mesh']:.2f} | "
              f"{t['checks']:.2f} | {t['element_matrices']:.2f} | {t['add_elements']:.2f} | "
              f"{t['assemble']:.2f} | {t['build']:.2f} | {t['total']:.2f} | "
              f"{r['peak_rss_gb']:.2f} | {r['load']:.1f} |")


if __name__ == "__main__":
    main()
