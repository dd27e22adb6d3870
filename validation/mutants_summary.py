#!/usr/bin/env python3
"""The mutation pass's results table (validation/MUTANTS.md) from the saved outcomes.

Reads validation/data/mutants/<file>/ (cargo-mutants' outcomes.json, the mutants
taken, the commit tested) and prints one Markdown row per file with its caught,
missed, unviable and timed-out counts, the missed share of the viable mutants, and
the pass's build and test time; then the totals, and every missed or timed-out mutant.
Where `bash validation/mutants.sh --recheck` ran those again on later sources (with
the tests added to kill them), <file>/recheck/ holds that run, and <file>/recheck-2/
and on the later rounds (each of the mutants the previous one still missed): the
table then also gives the mutants still missed after the last round, and the list
says which were killed.

    python3 validation/mutants_summary.py
"""

import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent / "data" / "mutants"
KINDS = {
    "CaughtMutant": "caught",
    "MissedMutant": "missed",
    "Unviable": "unviable",
    "Timeout": "timeout",
}


def outcomes(folder):
    data = json.loads((folder / "outcomes.json").read_text())
    rows = []
    for o in data["outcomes"]:
        scenario = o["scenario"]
        if not isinstance(scenario, dict) or "Mutant" not in scenario:
            continue  # the baseline, which the pass skips
        kind = KINDS.get(o["summary"])
        if kind is None:
            sys.exit(f"{folder}: unknown outcome {o['summary']!r}")
        seconds = sum(p["duration"] for p in o["phase_results"])
        rows.append((kind, scenario["Mutant"]["name"], seconds, scenario["Mutant"]["file"]))
    return rows


def recheck_rounds(folder):
    """<folder>/recheck, recheck-2, ... while each holds outcomes."""
    rounds = []
    n = 1
    while True:
        round_dir = folder / ("recheck" if n == 1 else f"recheck-{n}")
        if not (round_dir / "outcomes.json").is_file():
            return rounds
        rounds.append(round_dir)
        n += 1


def main():
    folders = sorted(p for p in ROOT.iterdir() if (p / "outcomes.json").is_file())
    if not folders:
        sys.exit(f"no outcomes under {ROOT}")
    print(
        "| file | mutants taken | caught | missed | unviable | timed out | missed / viable "
        "| still missed after recheck (/ viable) | hours |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    total = dict.fromkeys(KINDS.values(), 0)
    still_total = 0
    hours = 0.0
    notable = []
    # A file run in shards (<file>.shard-K-of-N) is one row: its parts summed.
    by_file = {}
    for folder in folders:
        by_file.setdefault(folder.name.split(".shard-")[0], []).append(folder)
    for parts in by_file.values():
        counts = dict.fromkeys(KINDS.values(), 0)
        still = 0
        h = 0.0
        takens = []
        name = parts[0].name
        for folder in parts:
            rows = outcomes(folder)
            # The rounds in order: a later one's outcome replaces an earlier one's.
            rechecked = {}
            for n, recheck in enumerate(recheck_rounds(folder), start=1):
                for kind, mutant, _, _ in outcomes(recheck):
                    rechecked[mutant] = (kind, n)
            for kind, mutant, _, _ in rows:
                counts[kind] += 1
                if kind in ("missed", "timeout"):
                    after = rechecked.get(mutant)
                    if after is None or after[0] != "caught":
                        still += 1
                    notable.append((kind, mutant, after))
            h += sum(sec for _, _, sec, _ in rows) / 3600
            taken_file = folder / "taken"
            takens.append(taken_file.read_text().strip() if taken_file.is_file() else "all")
            if rows:
                name = rows[0][3]
        taken = takens[0]
        if len(parts) > 1:
            # "shard K/N: PATTERN" for each part: the pattern, and how many of its N.
            pattern = taken.split(": ", 1)[1]
            of = taken.split("/", 1)[1].split(":", 1)[0]
            taken = f"{len(parts)} of {of} shards: {pattern}"
        taken = taken.replace("|", "\\|")  # a regex's alternatives, inside a table
        still_total += still
        hours += h
        viable = counts["caught"] + counts["missed"]
        share = f"{100 * counts['missed'] / viable:.1f} %" if viable else "-"
        still_share = f"{100 * still / viable:.1f} %" if viable else "-"
        for k in total:
            total[k] += counts[k]
        print(
            f"| {name} | `{taken}` | {counts['caught']} | {counts['missed']} | "
            f"{counts['unviable']} | {counts['timeout']} | {share} | {still} ({still_share}) "
            f"| {h:.2f} |"
        )
    viable = total["caught"] + total["missed"]
    share = f"{100 * total['missed'] / viable:.1f} %" if viable else "-"
    still_share = f"{100 * still_total / viable:.1f} %" if viable else "-"
    print(
        f"| **total** | | **{total['caught']}** | **{total['missed']}** | "
        f"{total['unviable']} | {total['timeout']} | **{share}** | "
        f"**{still_total} ({still_share})** | {hours:.2f} |"
    )
    if notable:
        print()
        for kind, name, after in notable:
            if after is None:
                then = "not rechecked"
            else:
                kind_then, n = after
                round_name = "the recheck" if n == 1 else f"recheck round {n}"
                if kind_then == "caught":
                    then = f"caught by {round_name}"
                else:
                    then = f"{kind_then} in {round_name}"
            print(f"- {kind}: `{name}` ({then})")


if __name__ == "__main__":
    main()
