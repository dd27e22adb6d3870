#!/usr/bin/env python3
"""The labelled gallery of the six shape classes: validation/figures/gallery-CLASS.png and
validation/GALLERY.md.

From the inflation run files that `vesicle validate --suite full` writes to validation/runs
(inflation-PHI-TBAR-levelL.h5), every state is analysed with `vesicle analyze --json`; for
each class the state with the largest classification margin is drawn (`vesicle render`,
coloured by the Gaussian curvature K, which shows folds, crumples and wrinkles) and listed
with its measured features. A class that no state reached is listed as missing.

    python3 validation/gallery.py [RUN.h5 ...]   # default: validation/runs/inflation-*.h5

The binary is target/release/vesicle unless VESICLE_BIN names another.
"""
import glob
import json
import os
import subprocess
import sys

import h5py

V = os.environ.get("VESICLE_BIN", "target/release/vesicle")
CLASSES = ["roll", "edge-fold", "polygonal-fold", "crumple", "wrinkle", "cap"]


def analyse(run, k):
    out = subprocess.run([V, "analyze", run, "--state", str(k), "--json"],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    runs = sys.argv[1:] or sorted(glob.glob("validation/runs/inflation-*.h5"))
    best = {}
    law_rows = []
    for run in runs:
        with h5py.File(run, "r", locking=False) as f:
            n = len(f["branch"]["vbar"])
            gt = f["branch"]["strain_tension"][:]
        dev_wide, dev_fft = [], []
        for k in range(n):
            a = analyse(run, k)
            a["strain_tension"] = float(gt[k])
            g = a["strain_tension"]
            if 1e-3 <= g <= 0.4:
                d = a["wrinkle_length_over_w"] - max(0.0, 1.0 - (g / 0.4) ** 0.2)
                dev_wide.append(d)
                if g >= 1e-2:
                    dev_fft.append(d)
            c = a["class"]
            if c not in best or a["margin"] > best[c][2]["margin"]:
                best[c] = (run, k, a)
        print(f"{run}: {n} states analysed", file=sys.stderr)
        rms = lambda d: (sum(x * x for x in d) / len(d)) ** 0.5 if d else float("nan")
        law_rows.append(f"| {run.split('/')[-1]} | {len(dev_wide)} | {rms(dev_wide):.3f} | "
                        f"{len(dev_fft)} | {rms(dev_fft):.3f} | "
                        f"{max((abs(x) for x in dev_fft), default=float('nan')):.3f} |")
    lines = [
        "# Gallery of the shape classes",
        "",
        "Made by `python3 validation/gallery.py` from the inflation runs of "
        "`vesicle validate --suite full` (" + ", ".join(runs) + "): for each class the "
        "state with the largest classification margin, drawn coloured by K R² (views z and "
        "iso). Features as `vesicle analyze` measures them (module doc of "
        "vesicle::analysis); the margin is the relative distance of the closest decision "
        "from its threshold (vesicle::analysis::classify).",
        "",
        "| class | run | state | v̄ | γ̃ | margin | E_strain/E | ⟨\\|K\\|⟩R² | turning angle | L/W | ⟨m⟩ | crumples | rim peaks | picture |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in CLASSES:
        if c not in best:
            lines.append(f"| {c} | not reached by these inflations | | | | | | | | | | | | |")
            continue
        run, k, a = best[c]
        png = f"validation/figures/gallery-{c}.png"
        subprocess.run([V, "render", run, "--state", str(k), "--color", "K", "--views", "z,iso",
                        "-o", png, "--force"], check=True, capture_output=True)
        m = a["wrinkle_number"]
        peaks = a["rim_peaks"] if isinstance(a["rim_peaks"], int) else len(a["rim_peaks"])
        lines.append(
            f"| {c} | {run.split('/')[-1]} | {k} | {a['vbar']:.5f} | {a['strain_tension']:.2e} | "
            f"{a['margin']:.2f} | {a['strain_fraction']:.2f} | {a['mean_abs_k_r2']:.3f} | "
            f"{a['turning_angle']:.2f} | {a['wrinkle_length_over_w']:.3f} | "
            f"{'—' if m is None else f'{m:.1f}'} | {a['crumples']} | {peaks} | "
            f"![{c}](figures/gallery-{c}.png) |")
    lines += [
        "",
        "## The wrinkle zone against the far-from-threshold law",
        "",
        "L/W of every state against 1 − (γ̃/0.4)^{1/5} (the same comparison as the "
        "inflation section of `vesicle validate`, here from the stored runs).",
        "",
        "| run | states, 1e-3 ≤ γ̃ ≤ 0.4 | RMS(L/W − law) | states, 1e-2 ≤ γ̃ ≤ 0.4 | RMS | max \\|dev\\| |",
        "|---|---|---|---|---|---|",
    ] + law_rows
    open("validation/GALLERY.md", "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
