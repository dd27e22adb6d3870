#!/usr/bin/env python3
"""Composite nets: the generator's figures and the flat reference's fidelity.

Regenerates the tables of validation/COMPOSITE_NETS.md that need no solve:

  python3 validation/composite_nets.py rim     # limit rim and A_s0 against h (Φ = 0.15)
  python3 validation/composite_nets.py paper   # Φ = 0.03, 0.08, 0.15 beyond the paper's resolution

Each row is one `vesicle mesh composite ... --json` run (the binary at
target/release/vesicle; build it with `cargo build --release`). Tables go to stdout.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("VESICLE_BIN", os.path.join(ROOT, "target", "release", "vesicle"))


def net(phi, n, extra=()):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "net.ply")
        cmd = [BIN, "mesh", "composite", "--solid-fraction", str(phi), "--rim-vertices", str(n),
               "-o", out, "--json", *extra]
        run = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "RAYON_NUM_THREADS": "1"})
        if run.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed: {run.stderr}")
        return json.loads(run.stdout.strip().splitlines()[-1])


def rim():
    phi = 0.15
    print(f"Φ = {phi}, default grading and fluid spacing, seed 1. h = 2πW/N is the rim spacing "
          "relative to W; deviations are relative to W, orders are log(e_k/e_{k+1})/log(h_k/h_{k+1}).\n")
    print("| N | vertices | h/W | max \\|r − W\\|/W of the limit rim | order | A_s0/πW² − 1 | order | min angle (°) | valences |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    prev = None
    for n in [24, 48, 96, 192, 384]:
        s = net(phi, n)
        r = s["reference_rim"]
        h = 2 * math.pi / n
        dev = r["max_radial_deviation"] / r["disc_radius"]
        area = r["reference_area"] / r["disc_area"] - 1
        if prev:
            p_dev = math.log(prev[1] / dev) / math.log(prev[0] / h)
            p_area = math.log(abs(prev[2]) / abs(area)) / math.log(prev[0] / h)
            orders = (f"{p_dev:.2f}", f"{p_area:.2f}")
        else:
            orders = ("—", "—")
        print(f"| {n} | {s['vertices']} | {h:.4f} | {dev:.3e} | {orders[0]} | {area:+.3e} | {orders[1]} | "
              f"{s['min_angle_deg']:.1f} | {s['min_valence']}..{s['max_valence']} |")
        prev = (h, dev, area)


def paper():
    print("Nets with at least 1000·√Φ rim vertices and at most 44,000 vertices. Wrinkle-number limits as the paper's "
          "appendix on mesh resolution counts them: two vertices per wave at the rim, m(W)/√Φ = N/(2√Φ), and its "
          "radial average over r ∈ [W/2, W] with m ∝ (r/W)^{3/2}, ⟨m⟩/√Φ = 0.659·m(W)/√Φ (the paper's 44k icosphere: "
          "700·√Φ rim vertices, 350 and 230).\n")
    print("| Φ | N | N/√Φ | fluid spacing H | vertices | solid vertices | irregular | valences | min angle (°) | h/W | m(W)/√Φ | ⟨m⟩/√Φ |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|")
    for phi, n, h in [(0.03, 180, 0.03), (0.08, 290, 0.04), (0.15, 400, 0.05)]:
        s = net(phi, n, ["--fluid-spacing", str(h)])
        print(f"| {phi} | {n} | {n / math.sqrt(phi):.0f} | {h} | {s['vertices']} | {s['solid_vertices']} | "
              f"{s['irregular_vertices']} | {s['min_valence']}..{s['max_valence']} | {s['min_angle_deg']:.1f} | "
              f"{s['rim_spacing_over_W']:.4f} | {s['max_wrinkles_at_rim_over_sqrt_phi']:.0f} | "
              f"{s['mean_wrinkles_over_sqrt_phi']:.0f} |")


if __name__ == "__main__":
    {"rim": rim, "paper": paper}[sys.argv[1]]()
