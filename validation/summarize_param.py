"""The "Continuation in t̄" section of validation/THIN.md, from the summaries and logs
that `bash validation/traces.sh tbar` writes to validation/traces/ (tbar3-start.json,
tbar3-TOL.json and tbar3-TOL.log for the three corrector tolerances).

    python3 validation/summarize_param.py     # prints the section (Markdown)
"""
import json
import re
import statistics
from collections import Counter
from pathlib import Path

OUT = Path(__file__).parent / "traces"
TOLERANCES = ["1e-10", "1e-9", "1e-8"]
# t̄ ranges of the per-range table (upper bound included).
RANGES = [(1e-2, 5e-3), (5e-3, 2e-3), (2e-3, 1.5e-3), (1.5e-3, 1.2e-3), (1.2e-3, 0.0)]
STATE = re.compile(r"^state \d+: step (\d+)\s+tbar = (\S+).*ds = (\S+)\s+(\d+) Newton iterations")


def steps(log):
    """(t̄, ds, corrector iterations) of every accepted step (not the start)."""
    rows = []
    for line in log.read_text().splitlines():
        m = STATE.match(line)
        if m and int(m.group(1)) > 0:
            rows.append((float(m.group(2)), float(m.group(3)), int(m.group(4))))
    return rows


def section():
    runs = [(t, OUT / f"tbar3-{t}.json", OUT / f"tbar3-{t}.log") for t in TOLERANCES]
    runs = [(t, json.loads(j.read_text()), steps(log)) for t, j, log in runs if j.is_file()]
    if not runs:
        return ""
    start = json.loads((OUT / "tbar3-start.json").read_text())
    lines = [
        "## Continuation in t̄ at fixed v̄ (level 3)",
        "",
        "`vesicle trace --parameter tbar --log` follows the composite Φ = 0.15, β = 1, ν = 1/3 at "
        "v̄ = 0.95 on icosphere level 3 (642 control points) from t̄ = 1e-2 down to 1e-3 in ln t̄, "
        "with the start's stabilization anchor held (`--fixed-anchor`), at three corrector "
        "tolerances. One thread per run (RAYON_NUM_THREADS=1) on a 2-core machine shared with "
        "another engineer's builds and runs. Made by `bash validation/traces.sh tbar`:",
        "",
        "    vesicle solve --mesh meshes/icosphere-3.off --solid-fraction 0.15 --tbar 1e-2 --vbar 0.95 -o start.h5",
        "    vesicle trace --from start.h5 --parameter tbar --log --end 1e-3 --fixed-anchor --ds 0.5 --ds-max 1 --tolerance TOL --out tbar3-TOL.h5",
        "",
        f"The start: {start['iterations']} Newton iterations from the flat cap "
        f"({start['timings']['total_s']:.0f} s), Ē = {start['energy']:.10f}.",
        "",
        "| tolerance | accepted steps | rejected | Newton its/step: mean | median | max | histogram | Ē at the end | t̄ at the end | trace wall s | median s/step |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t, s, rows in runs:
        its = s["newton_iterations"]
        hist = ", ".join(f"{k}: {n}" for k, n in sorted(Counter(its).items()))
        lines.append(
            f"| {t} | {s['accepted_steps']} | {s['rejected_steps']} | {statistics.mean(its):.2f} | "
            f"{statistics.median(its):g} | {max(its)} | {hist} | "
            f"{energy_last(t):.10f} | {s['parameter_last']:.6e} | {s['wall_s']:.0f} | "
            f"{statistics.median(s['step_s']):.2f} |"
        )
    lines += [
        "",
        "Accepted steps, corrector iterations and step lengths (scaled arclength, ≈ δ ln t̄ here: "
        "the tangent lies almost along λ) by range of t̄:",
        "",
        "| tolerance | t̄ range | steps | its mean | its max | median ds |",
        "|---|---|---|---|---|---|",
    ]
    for t, _, rows in runs:
        for hi, lo in RANGES:
            r = [x for x in rows if lo < x[0] <= hi]
            if r:
                lines.append(
                    f"| {t} | ({lo:g}, {hi:g}] | {len(r)} | "
                    f"{statistics.mean(x[2] for x in r):.2f} | {max(x[2] for x in r)} | "
                    f"{statistics.median(x[1] for x in r):.1e} |"
                )
    lines += [
        "",
        "Every rejection is the corrector's divergence test at its second iteration: the "
        "residual after the first iteration is already small (1e-8 … 1e-5) and does not halve "
        "in the second. Down to t̄ ≈ 2e-3 the steps are long (ds ≈ 0.3-0.5, a factor 1.3-1.6 "
        "in t̄ per step, 4-5 iterations). Below t̄ ≈ 1.5e-3 the accepted step collapses to "
        "ds ≈ 1e-3 (0.1 % in t̄ per step), for all three tolerances alike: near t̄ = 1e-3 even "
        "a step of 0.25 % in t̄ fails (1.3e-7 after the first iteration, 1.7e-7 after the "
        "second, at tolerance 1e-8). That is no round-off floor (accepted states reach "
        "≤ 5e-11 at tolerance 1e-10) but the corrector's region of contraction shrinking as "
        "the membrane stiffens (Y = β/(t̄R)² ∝ t̄⁻²): the step control keeps growing ds by "
        "4/3 after each 3-iteration step and halves it after each failure, so a third of the "
        "steps are rejected. A damped second corrector iteration (or one tolerated "
        "non-decrease) is the obvious next try; it would change the engine for the v̄ traces "
        "too and was not done here. The parameter derivative G_λ = −2∇E_strain (exact for "
        "ln t̄) is checked against a finite difference of the residual by "
        "`cargo test --release --test trace_parameter` (agreement 6e-10 on level 2). The "
        "three runs overlapped with each other and with builds on the 2 cores: wall times "
        "are indicative only.",
        "",
    ]
    return "\n".join(lines)


def energy_last(t):
    for line in reversed((OUT / f"tbar3-{t}.log").read_text().splitlines()):
        m = re.search(r"^state .*Ē = (\S+)", line)
        if m:
            return float(m.group(1))
    return float("nan")


if __name__ == "__main__":
    print(section())
