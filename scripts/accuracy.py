#!/usr/bin/env python3
"""The accuracy study that decides the default integrator (docs/model.md, "Accuracy study").

Runs kudaku-sim on the drop test over a (y_p, b_p) grid and on the paper's patterns (a)-(d), with
  - implicit Euler at 1 ms (CG 1e-4, <= 40 iterations: the implicit integrator's shipped settings),
  - symplectic Euler with N substeps for the given counts (N = 0: the count the stability bound
    gives at the shipped safety share),
against a converged reference: symplectic Euler with the step halved until the outcome stops
changing (N = 16, 32, 64, 128; the table shows the differences between successive halvings).

For every run it compares with the reference: the outcome class of each body, the broken and
yielded fractions at the end, the centre-of-mass trajectory (largest distance from the
reference's over the run, sampled every 10 ms) and the energy (kinetic + elastic; largest
difference from the reference's over the run, as a share of the reference's largest energy: the
drives of patterns (c) and (d) add energy), and it reports
the cost per tick (mean step time of the run; on a shared machine an indication only, the
benchmarks in docs/performance.md give the timed figures).

  scripts/accuracy.py [--sim build/server/app/kudaku-sim] [--jobs 2] [--only drop|patterns]
                      [--counts 0,2,3,4,6,8] [--refs 16,32,64,128] [--json FILE]
                      [--from-json FILE]   (the tables again from a --json FILE, nothing run)

Prints Markdown tables (the ones in docs/model.md). Progress goes to stderr.
"""
import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The drop test grid: y_p x (b_p - y_p), 1 s each (as the map of docs/reproduction.md).
DROP_YP = [1.002, 1.01, 1.02, 1.04, 1.08]
DROP_GAP = [0.01, 0.04, 0.1, 0.6]
PATTERNS = ["pattern_a", "pattern_b", "pattern_c", "pattern_d"]


def cases(only):
    out = []
    if only in (None, "drop"):
        for yp in DROP_YP:
            for gap in DROP_GAP:
                bp = round(yp + gap, 6)
                out.append((f"drop ({yp:g}, {bp:g})", "config/scenes/drop.yaml",
                            [f"materials.ball.yield_ratio={yp}", f"materials.ball.break_ratio={bp}"], None))
    if only in (None, "patterns"):
        for p in PATTERNS:
            out.append((f"{p}", f"config/scenes/{p}.yaml", [], None))
    return out


def variants(counts, refs):
    v = [("implicit 1 ms", ["solver.integrator=implicit"])]
    for n in counts:
        v.append((f"symplectic x{n}" if n else "symplectic (bound)", [f"solver.substeps={n}"]))
    for n in refs:
        v.append((f"ref x{n}", [f"solver.substeps={n}", f"solver.max_substeps={max(64, n)}"]))
    return v


def run(sim, scene, overrides, duration):
    args = [sim, os.path.join(ROOT, scene), "--quiet", "--json", "-", "--sample-every", "0.01"]
    if duration:
        args += ["--duration", str(duration)]
    for o in overrides:
        args += ["--set", o]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        return {"error": p.stderr.strip()}
    return json.loads(p.stdout)


def energy(sample):
    return sample["kinetic_j"] + sample["elastic_j"]


def compare(run_, ref):
    """Errors of one run against the reference."""
    if "error" in run_ or "error" in ref:
        return None
    out = {"class": [], "broken": [], "yielded": [], "com_mm": 0.0, "energy": 0.0}
    for b, rb in zip(run_["bodies"], ref["bodies"]):
        out["class"].append(b["class"] == rb["class"])
        out["broken"].append(abs(b["broken_fraction"] - rb["broken_fraction"]))
        out["yielded"].append(abs(b["yielded_fraction"] - rb["yielded_fraction"]))
    e0 = max(energy(s) for s in ref["samples"]) or 1.0
    for s, rs in zip(run_["samples"], ref["samples"]):
        for b, rb in zip(s["bodies"], rs["bodies"]):
            d = math.dist(b["center_of_mass_m"], rb["center_of_mass_m"])
            out["com_mm"] = max(out["com_mm"], 1e3 * d)
        out["energy"] = max(out["energy"], abs(energy(s) - energy(rs)) / e0)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(ROOT, "build/server/app/kudaku-sim"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", choices=["drop", "patterns"])
    ap.add_argument("--counts", default="0,2,3,4,6,8")
    ap.add_argument("--refs", default="16,32,64,128")
    ap.add_argument("--json", help="also write every run's summary to this file")
    ap.add_argument("--from-json", help="print the tables from a file written by --json; run nothing")
    a = ap.parse_args()
    counts = [int(x) for x in a.counts.split(",") if x != ""]
    refs = [int(x) for x in a.refs.split(",") if x != ""]
    cs = cases(a.only)
    vs = variants(counts, refs)
    if a.from_json:
        with open(a.from_json) as fh:
            saved = json.load(fh)
        res = {tuple(k.split(" | ", 1)): v for k, v in saved.items()}
    else:
        jobs = {}
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
            for label, scene, over, dur in cs:
                for vname, vover in vs:
                    jobs[(label, vname)] = ex.submit(run, a.sim, scene, over + vover, dur)
            done = 0
            for f in concurrent.futures.as_completed(jobs.values()):
                done += 1
                print(f"\r  {done}/{len(jobs)} runs", end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
        res = {k: f.result() for k, f in jobs.items()}
    if a.json and not a.from_json:
        with open(a.json, "w") as fh:
            json.dump({f"{k[0]} | {k[1]}": v for k, v in res.items()}, fh)
    ref_name = f"ref x{refs[-1]}"

    # 1. Convergence of the reference: successive halvings.
    print("### Convergence of the reference (symplectic Euler, step halved)\n")
    print("Largest change over the cases between successive halvings (broken / yielded fraction of "
          "any body, centre of mass [mm], energy [share of the largest energy]), and the classes that "
          "changed:\n")
    print("| from | to | broken | yielded | centre of mass [mm] | energy | classes changed |")
    print("|---|---|---|---|---|---|---|")
    for lo, hi in zip(refs, refs[1:]):
        worst = {"broken": 0.0, "yielded": 0.0, "com_mm": 0.0, "energy": 0.0}
        changed = []
        for label, *_ in cs:
            c = compare(res[(label, f"ref x{lo}")], res[(label, f"ref x{hi}")])
            if c is None:
                continue
            worst["broken"] = max(worst["broken"], max(c["broken"]))
            worst["yielded"] = max(worst["yielded"], max(c["yielded"]))
            worst["com_mm"] = max(worst["com_mm"], c["com_mm"])
            worst["energy"] = max(worst["energy"], c["energy"])
            if not all(c["class"]):
                changed.append(label)
        print(f"| x{lo} | x{hi} | {worst['broken']:.3f} | {worst['yielded']:.3f} | {worst['com_mm']:.2f} | "
              f"{worst['energy']:.3f} | {', '.join(changed) if changed else 'none'} |")

    # 2. Each variant against the reference, summed over the cases.
    print(f"\n### Against the reference ({ref_name})\n")
    print("Over all cases: bodies in the reference's class; mean and largest error of the broken and "
          "yielded fractions; mean of the largest centre-of-mass distance [mm] and of the largest "
          "energy difference [share of the reference's largest energy]; mean step time [us] and substeps.\n")
    print("| variant | class agreement | broken: mean / max | yielded: mean / max | centre of mass [mm] | "
          "energy | step [us] | substeps |")
    print("|---|---|---|---|---|---|---|---|")
    for vname, _ in vs:
        if vname == ref_name:
            continue
        agree = total = 0
        br, yl, cm, en, cost, subs = [], [], [], [], [], []
        for label, *_ in cs:
            r = res[(label, vname)]
            c = compare(r, res[(label, ref_name)])
            if c is None:
                continue
            agree += sum(c["class"])
            total += len(c["class"])
            br += c["broken"]
            yl += c["yielded"]
            cm.append(c["com_mm"])
            en.append(c["energy"])
            cost.append(r["step_us"]["mean"])
            subs.append(r.get("substeps", 1))
        if not total:
            print(f"| {vname} | (failed) | | | | | | |")
            continue
        mean = lambda v: sum(v) / len(v)
        sub = f"{min(subs)}-{max(subs)}" if min(subs) != max(subs) else f"{subs[0]}"
        print(f"| {vname} | {agree}/{total} | {mean(br):.3f} / {max(br):.3f} | {mean(yl):.3f} / {max(yl):.3f} | "
              f"{mean(cm):.2f} | {mean(en):.3f} | {mean(cost):.0f} | {sub} |")

    # 3. Per case: classes and broken fractions.
    shown = [v for v, _ in vs if not v.startswith("ref x") or v == ref_name]
    print("\n### Per case: class and broken fraction of each body\n")
    print("| case | " + " | ".join(shown) + " |")
    print("|---|" + "---|" * len(shown))
    for label, *_ in cs:
        cells = []
        for v in shown:
            r = res[(label, v)]
            if "error" in r:
                cells.append("(refused)" if "stability" in r["error"] else "(failed)")
                continue
            cells.append(" / ".join(f"{b['class']} {b['broken_fraction']:.3f}" for b in r["bodies"]))
        print(f"| {label} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
