#!/usr/bin/env python3
"""The real-furniture table: runs evaluated by scripts/real-dev.sh, per category and pooled
over categories (each category through its own model), k = 1 and 2, each toolkit evaluated
(original, blended, box), beside the random reference on the same samples.

    scripts/real_dev_report.py [--real-dev-out runs/real-dev] [--title TEXT] \\
        chair=RUN[,RUN…] table=RUN[,RUN…] storage=RUN[,RUN…]  >  table.md

Each RUN is a run name under --real-dev-out (its samples.jsonl, fit-eval's one line a
sample); several runs of a category are seeds. Figures: the mean over seeds ± the sample
standard deviation over seeds, and in brackets the half-width of the 95 % interval over
samples (normal approximation, 1.96 · s / √n, the mean over seeds of each seed's). Pooled
rows average every sample of the categories given, so larger categories weigh more. The
random reference is fit-eval's `--baseline random` (random selection, identity poses), one
draw. Standard library only.
"""

import argparse
import json
import math
import os
import statistics
import sys
from pathlib import Path

METRICS = [("ma", "MA"), ("pa", "PA"), ("ca", "CA")]


def load(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.strip():
                rows.append(json.loads(line))
    return rows


def half_width(values):
    if len(values) < 2:
        return float("nan")
    return 1.96 * statistics.stdev(values) / math.sqrt(len(values))


def cell(per_seed, metric):
    """per_seed: list (one per seed) of sample lists; → 'mean ± std [ci]' in percent."""
    means, cis, n = [], [], 0
    for samples in per_seed:
        vals = [s["metrics"][metric] for s in samples if s["metrics"][metric] is not None]
        if not vals:
            continue
        means.append(100 * sum(vals) / len(vals))
        cis.append(100 * half_width(vals))
        n = len(vals)
    if not means:
        return "n/a"
    m = sum(means) / len(means)
    ci = sum(cis) / len(cis)
    if len(means) > 1:
        return f"{m:.1f} ± {statistics.stdev(means):.1f} [{ci:.1f}]"
    return f"{m:.1f} [{ci:.1f}]"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--real-dev-out", default="runs/real-dev")
    ap.add_argument("--title", default="")
    ap.add_argument("--no-random", action="store_true",
                    help="no random-reference columns (for runs evaluated without one)")
    ap.add_argument("--out", help="write the table here (with a line naming the command, "
                    "commit, date and machine) instead of printing it")
    ap.add_argument("groups", nargs="+", help="CATEGORY=RUN[,RUN...]")
    a = ap.parse_args()
    root = Path(a.real_dev_out)
    cats = []
    for g in a.groups:
        if "=" not in g:
            sys.exit(f"real_dev_report.py: '{g}' is not CATEGORY=RUN[,RUN...]")
        cat, runs = g.split("=", 1)
        seeds = []
        for run in runs.split(","):
            f = root / run / "samples.jsonl"
            if not f.is_file():
                sys.exit(f"real_dev_report.py: {f} missing (run scripts/real-dev.sh on {run})")
            seeds.append(load(f))
        randoms = sorted(root.glob(f"random-{cat}-*/samples.jsonl"))
        if a.no_random:
            cats.append((cat, seeds, []))
            continue
        if not randoms:
            sys.exit(f"real_dev_report.py: no {root}/random-{cat}-*/samples.jsonl")
        cats.append((cat, seeds, load(randoms[0])))
    n_seeds = {len(s) for _, s, _ in cats}
    lines = []
    emit = lines.append  # the table's lines, printed or written at the end
    if a.title:
        emit(f"{a.title}\n")
    if a.no_random:
        emit("| category | items | k | toolkit | samples | MA ↑ | PA ↑ | CA ↑ |")
        emit("|---|---|---|---|---|---|---|---|")
    else:
        emit("| category | items | k | toolkit | samples | MA ↑ | PA ↑ | CA ↑ | random MA | random PA |")
        emit("|---|---|---|---|---|---|---|---|---|---|")
    rows = [(c, s, r) for c, s, r in cats]
    if len(cats) > 1 and len(n_seeds) == 1:
        pooled = [sum((s[i] for _, s, _ in cats), []) for i in range(n_seeds.pop())]
        rows.append(("pooled", pooled, sum((r for _, _, r in cats), [])))
    for cat, seeds, rnd in rows:
        items = len({s["shape"] for s in seeds[0]})
        for k in (1, 2):
            for tk in ("original", "blended", "box"):
                sel = [[s for s in seed if s["k"] == k and s["toolkit_kind"] == tk] for seed in seeds]
                if not sel[0]:
                    continue
                r = [[s for s in rnd if s["k"] == k and s["toolkit_kind"] == tk]]
                cells = [cell(sel, m) for m, _ in METRICS]
                if not a.no_random:
                    cells += [cell(r, "ma"), cell(r, "pa")]
                emit(f"| {cat} | {items} | {k} | {tk} | {len(sel[0])} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    if not a.out:
        sys.stdout.write(text)
        return
    import datetime
    import platform
    import subprocess

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "unknown"
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    out_flag = "" if a.real_dev_out == "runs/real-dev" else f"--real-dev-out {a.real_dev_out} "
    cmd = "scripts/real_dev_report.py " + out_flag + " ".join(a.groups)
    meta = (f"`{cmd}` at `{commit}`, {datetime.date.today().isoformat()}, {cpu} "
            f"({os.cpu_count()} cores, {platform.system()}); the runs' evaluations by "
            "`scripts/real-dev.sh`.\n\n")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(a.out).with_suffix(".tmp")
    tmp.write_text(meta + text)
    tmp.replace(a.out)
    sys.stderr.write(f"wrote {a.out}\n")


if __name__ == "__main__":
    main()
