#!/usr/bin/env python3
"""The table of validation/COMPOSITE_NETS.md's section on radial fluid motion, from
the results of `bash validation/composite_radial.sh N ...` in
validation/data/composite_radial/n<N>.json: per net, the state the t̄ trace ended in
(t̄, Ē, γ̄, P̄), how it ended, the smallest control-triangle angles, and the times.
Observed orders are printed for consecutive nets that both reached t̄ = 1e-2 and for
which a third, finer one exists (Richardson: the error is not known otherwise).

    python3 validation/composite_radial.py
"""
import glob
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def rows():
    out = []
    for path in glob.glob(os.path.join(HERE, "data", "composite_radial", "n*.json")):
        with open(path) as f:
            out.append(json.load(f))
    return sorted(out, key=lambda r: r["rim_vertices"])


def landed(r):
    return "exit_code" not in r["trace"] and abs(r["last_state"]["tbar"] / 1e-2 - 1) < 1e-12


def main():
    table = rows()
    print("| N | vertices | t̄ reached | Ē | γ̄ | P̄ | trace | min fluid angle (°): input / t̄ = 0.1 / last | min solid angle (°), last | CPU s: solve / trace |")
    print("|---:|---:|---:|---:|---:|---:|---|---|---:|---|")
    for r in table:
        s, a = r["last_state"], r["min_control_angle_deg"]
        if "exit_code" in r["trace"]:
            ended = "failed: " + (r["trace"]["error"] or "").split(": ", 1)[-1][:90]
        else:
            ended = f"{r['trace']['accepted_steps']} steps, {r['trace']['stop']}"
        print(
            f"| {r['rim_vertices']} | {r['net']['vertices']} | {s['tbar']:.6g} | {s['energy']:.10f} "
            f"| {s['tension']:.6f} | {s['pressure']:.6f} | {ended} "
            f"| {a['input']['fluid']:.1f} / {a['first_state']['fluid']:.1f} / {a['last_state']['fluid']:.1f} "
            f"| {a['last_state']['solid']:.1f} "
            f"| {r['time']['solve']['cpu_s']:.0f} / {r['time']['trace']['cpu_s']:.0f} |"
        )
    done = [r for r in table if landed(r)]
    for name in ("energy", "tension", "pressure"):
        for a, b, c in zip(done, done[1:], done[2:]):
            d1 = b["last_state"][name] - a["last_state"][name]
            d2 = c["last_state"][name] - b["last_state"][name]
            ratio = b["rim_vertices"] / a["rim_vertices"]
            order = math.log(abs(d1 / d2)) / math.log(ratio) if d2 != 0 else float("nan")
            print(f"{name}: N = {a['rim_vertices']}, {b['rim_vertices']}, {c['rim_vertices']}: observed order {order:.2f}")
    if len(done) < 3:
        print(f"(observed orders need three nets at t̄ = 1e-2; {len(done)} reached it)")


if __name__ == "__main__":
    main()
