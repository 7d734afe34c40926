#!/usr/bin/env python3
"""Accuracy of the 1 ms step against a small-step reference, on the drop test (docs/model.md).

For each (y_p, b_p): kudaku-sim at dt = 1 ms with CG tolerances 1e-3, 1e-4 (shipped) and 1e-6,
and the reference at dt = 0.05 ms with CG converged to 1e-8. Prints a Markdown table of the
centre-of-mass height, broken and yielded fractions and class at the end of the run.

  scripts/accuracy.py [--duration 0.3] [--sim build/server/app/kudaku-sim]
"""
import argparse
import concurrent.futures
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAIRS = [(1.2, 1.3), (1.04, 1.06), (1.002, 1.6), (1.01, 1.05), (1.01, 1.02)]


def run(sim, scene, duration, yp, bp, dt, tol, cap):
    args = [sim, scene, "--quiet", "--json", "-", "--duration", str(duration),
            "--set", f"dt={dt}", "--set", f"solver.tolerance={tol}",
            "--set", f"solver.max_iterations={cap}",
            "--set", f"materials.ball.yield_ratio={yp}", "--set", f"materials.ball.break_ratio={bp}"]
    j = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    b = j["bodies"][0]
    return {"z_mm": 1e3 * b["center_of_mass_m"][2], "broken": b["broken_fraction"],
            "yielded": b["yielded_fraction"], "class": b["class"], "cg": j["cg_iterations"]["mean"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(ROOT, "build/server/app/kudaku-sim"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config/scenes/drop.yaml"))
    ap.add_argument("--duration", type=float, default=0.3)
    a = ap.parse_args()
    runs = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
        for yp, bp in PAIRS:
            for tol in (1e-3, 1e-4, 1e-6):
                runs[(yp, bp, tol)] = ex.submit(run, a.sim, a.scene, a.duration, yp, bp, 1e-3, tol, 40)
            runs[(yp, bp, "ref")] = ex.submit(run, a.sim, a.scene, a.duration, yp, bp, 5e-5, 1e-8, 400)
    print(f"drop test, {a.duration} s; 1 ms step with CG tolerance 1e-3 / 1e-4 / 1e-6 | reference 0.05 ms\n")
    print("| (y_p, b_p) | COM height [mm] | broken fraction | yielded fraction | class | CG iterations/step |")
    print("|---|---|---|---|---|---|")
    for yp, bp in PAIRS:
        r = [runs[(yp, bp, t)].result() for t in (1e-3, 1e-4, 1e-6)]
        ref = runs[(yp, bp, "ref")].result()
        def cell(key, fmt):
            return " / ".join(fmt.format(x[key]) for x in r) + " \\| " + fmt.format(ref[key])
        print(f"| ({yp:g}, {bp:g}) | {cell('z_mm', '{:.1f}')} | {cell('broken', '{:.3f}')} | "
              f"{cell('yielded', '{:.3f}')} | {cell('class', '{}')} | "
              + " / ".join(f"{x['cg']:.1f}" for x in r) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
