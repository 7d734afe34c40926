#!/usr/bin/env python3
"""Map the drop test's outcome over a grid of (y_p, b_p - y_p) with kudaku-sim.

Prints a Markdown table (class, with broken / yielded fractions) for docs/model.md. Runs the
scenes in parallel, one kudaku-sim per core.

  scripts/drop_map.py [--gamma 0.01] [--duration 1.0] [--sim build/server/app/kudaku-sim]
                      [--set PATH=VALUE]...   (e.g. --set solver.integrator=implicit for gamma = 10)
"""
import argparse
import concurrent.futures
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(sim, scene, yp, bp, gamma, duration, extra):
    args = [sim, scene, "--quiet", "--json", "-", "--duration", str(duration),
            "--set", f"materials.ball.yield_ratio={yp}", "--set", f"materials.ball.break_ratio={bp}",
            "--set", f"materials.ball.gamma={gamma}"]
    for o in extra:
        args += ["--set", o]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)["bodies"][0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(ROOT, "build/server/app/kudaku-sim"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config/scenes/drop.yaml"))
    ap.add_argument("--gamma", type=float, default=0.01, help="dashpot [N s/m]")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds")
    ap.add_argument("--yield-ratios", default="1.002,1.005,1.01,1.02,1.03,1.04,1.05,1.08,1.2")
    ap.add_argument("--gaps", default="0.01,0.02,0.04,0.1,0.3,0.6", help="b_p - y_p values")
    ap.add_argument("--set", action="append", default=[], help="an extra scene override (repeatable)")
    a = ap.parse_args()
    yps = [float(v) for v in a.yield_ratios.split(",")]
    gaps = [float(v) for v in a.gaps.split(",")]
    jobs = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 2)) as ex:
        for yp in yps:
            for gap in gaps:
                bp = round(yp + gap, 6)
                jobs[(yp, gap)] = ex.submit(run, a.sim, a.scene, yp, bp, a.gamma, a.duration, a.set)
    print(f"gamma = {a.gamma} N s/m, {a.duration} s, cells: class (broken %, yielded %)\n")
    print("| y_p \\ b_p - y_p | " + " | ".join(f"{g:g}" for g in gaps) + " |")
    print("|---|" + "---|" * len(gaps))
    for yp in yps:
        cells = []
        for gap in gaps:
            b = jobs[(yp, gap)].result()
            cells.append(f"{b['class']} ({100 * b['broken_fraction']:.0f}, {100 * b['yielded_fraction']:.0f})")
        print(f"| {yp:g} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
