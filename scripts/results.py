#!/usr/bin/env python3
"""docs/results.md from docs/results.in.md and the tables' own result files, so that the
numbers in the page are the numbers the runs wrote.

    scripts/results.py [--template docs/results.in.md] [--out docs/results.md] [--check]
    scripts/results.py --keep RUN_DIR results/NAME

The result files the template names live under results/, which is in the repository (runs/,
with the checkpoints, is not): --keep copies a run folder's small result files (*.csv, *.json,
*.toml and the figures fig*.png, not its checkpoints, curves or subfolders) to results/NAME,
so that the page can be rebuilt from a clean checkout.

The template is Markdown with these directives:

  @table DIR [COMMAND]  (a line of its own) the table scripts/table.sh wrote in DIR: a line
                        citing DIR/meta.json (command, commit, config, seeds, seconds), then
                        DIR/seeds-table1-test.csv as mean ± std (or, for one seed,
                        DIR/compare-table1-test.csv; table3-test for Table 3, whose rows
                        are pair kinds with their proportion). A table that has not been run
                        says so and gives the command that runs it (COMMAND, else table.sh's
                        default form); nothing is made up.
  @rows DIR             the same table without the meta line, for results not made by
                        table.sh (the template's text gives their commands)
  @include FILE         (a line of its own) the Markdown FILE (a results/ path) as it is, for
                        tables other scripts write (scripts/real_dev_report.py --out), or a
                        line saying it has not been made
  @figure FILE CAPTION  (a line of its own) the image FILE (a results/ path) with CAPTION,
                        linked from OUT's folder, or a line saying it has not been made
  {{DIR|RUN|K|GROUP|METRIC}}
                        one cell, inline: METRIC (ma, scd, scd_added, pa, ca) of variant RUN at
                        k = K and toolkit GROUP, as "mean ± std" ("mean" for one seed), so
                        that the readings cite the same numbers as the tables.

--check exits 1 (printing the first differing line) when OUT is not what the template and
the result files give now, instead of writing it. Standard library only.
"""

import argparse
import csv
import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PERCENT = {"ma", "pa", "ca"}
HEADER = "| run | k | toolkit | seeds | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ |"
HEADER3 = "| run | k | pair | seeds | prop. | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ |"
METRICS = ["ma", "scd", "scd_added", "pa", "ca"]


KEEP_SUFFIXES = {".csv", ".json", ".toml"}
# Figures a table makes (fig3a-test.png); a run's own curves.png stays in runs/.
KEEP_FIGURE_PREFIX = "fig"
KEEP_MAX_BYTES = 1 << 20


class Missing(Exception):
    """A result file the template names is not there."""


def fmt(metric, mean, std=None):
    if mean != mean:  # NaN: MA when the parts are known
        return "n/a"
    scale, digits = (100.0, 2) if metric in PERCENT else (1.0, 4)
    text = f"{scale * mean:.{digits}f}"
    if std is not None:
        text += f" ± {scale * std:.{digits}f}"
    return text


def stem_of(dir_):
    """The evaluation files a table folder holds: table3-test (Table 3) or table1-test."""
    for stem in ("table3-test", "table1-test"):
        if (dir_ / f"compare-{stem}.csv").is_file() or (dir_ / f"seeds-{stem}.csv").is_file():
            return stem
    raise Missing(f"{dir_}: no seeds-tableN-test.csv or compare-tableN-test.csv (N = 1 or 3)")


def rows_of(dir_):
    """(rows, seeded): rows as dicts of the seeds CSV, or of the per-run CSV."""
    stem = stem_of(dir_)
    seeds = dir_ / f"seeds-{stem}.csv"
    if seeds.is_file():
        with seeds.open() as f:
            return list(csv.DictReader(f)), True
    with (dir_ / f"compare-{stem}.csv").open() as f:
        return list(csv.DictReader(f)), False


def cell_text(row, metric, seeded):
    if metric not in METRICS:
        raise Missing(f"no metric '{metric}' (one of {', '.join(METRICS)})")
    mean = float(row[metric])
    # One seed has no spread: its std (written as 0) is not shown.
    std = float(row[f"{metric}_std"]) if seeded and int(row["seeds"]) > 1 else None
    return fmt(metric, mean, std)


def table(name, command=None):
    dir_ = ROOT / name
    meta_file = dir_ / "meta.json"
    if not meta_file.is_file():
        t = dir_.name.removeprefix("table")
        runs = Path("runs", *Path(name).parts[1:])
        command = command or f"scripts/table.sh {t} --seeds 3 --out {runs.parent}"
        return [
            f"*Not run yet:* no result in `{name}` (`{command}` runs it in `{runs}` and keeps "
            f"its result files here)."
        ]
    meta = json.loads(meta_file.read_text())
    minutes = int(meta["seconds"]) / 60
    line = (
        f"Command: `{meta['command']}` at commit `{meta['commit']}` (config "
        f"`{meta['config']}`, {meta['seeds']} seed{'s' if int(meta['seeds']) > 1 else ''}), "
        f"finished {meta['finished']}, {minutes:.0f} min in that call"
    )
    # Tables made over several calls (variants reused from earlier calls) also say what
    # their variants took as they ran, and at which commits.
    if "variant_seconds" in meta:
        line += (
            f"; the variants' trainings and evaluations {int(meta['variant_seconds']) / 60:.0f}"
            f" min in all (commits `{meta['variant_commits']}`)"
        )
    # Variants trained side by side (table.sh --jobs) took longer each than alone.
    if int(meta.get("jobs", 1)) > 1:
        line += f"; {meta['jobs']} variants at a time (`--jobs`), each timed beside the others"
    # A table with variants not run yet (`missing`, written by table.sh; older tables have
    # only `only`, the --only of the call that made them): its rows are the variants finished
    # so far (that call's and earlier ones', table.sh joins them).
    if meta.get("missing", meta.get("only")):
        with (dir_ / f"compare-{stem_of(dir_)}.csv").open(newline="") as f:
            runs = dict.fromkeys(r["run"] for r in csv.DictReader(f))
        done = ", ".join(f"`{r}`" for r in runs)
        line += f"; **partial**: the runs so far are {done}"
    return [line + ".", ""] + rows_table(name)


def rows_table(name):
    pairs = stem_of(ROOT / name) == "table3-test"
    rows, seeded = rows_of(ROOT / name)
    header = HEADER3 if pairs else HEADER
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    for r in rows:
        seeds = r["seeds"] if seeded else "1"
        cells = " | ".join(cell_text(r, m, seeded) for m in METRICS)
        if pairs:
            cells = f"{fmt('ma', float(r['proportion']))} | {cells}"
        lines.append(f"| {r['run']} | {r['k']} | {r['group']} | {seeds} | {cells} |")
    return lines


def cell(match):
    dir_, run, k, group, metric = match.group(1).split("|")
    rows, seeded = rows_of(ROOT / dir_)
    for r in rows:
        if r["run"] == run and r["k"] == k and r["group"] == group:
            return cell_text(r, metric, seeded)
    raise Missing(f"{dir_}: no row {run} / k = {k} / {group}")


def figure(path, caption, out_dir):
    if not (ROOT / path).is_file():
        return [f"*Not made yet:* no figure `{path}` (its table's command above makes it)."]
    rel = Path(os.path.relpath(ROOT / path, out_dir))
    return [f"![{caption}]({rel.as_posix()})"]


def render(template, out_dir):
    out = []
    for line in template.splitlines():
        if line.startswith("@figure "):
            words = line.split(maxsplit=2)[1:]
            out.extend(figure(words[0], words[1] if len(words) > 1 else words[0], out_dir))
        elif line.startswith("@include "):
            path = ROOT / line.split(maxsplit=1)[1].strip()
            if path.is_file():
                out.extend(path.read_text().rstrip("\n").splitlines())
            else:
                out.append(f"*Not made yet:* no `{path.relative_to(ROOT)}`.")
        elif line.startswith("@rows "):
            out.extend(rows_table(line.split(maxsplit=1)[1].strip()))
        elif line.startswith("@table "):
            words = line.split(maxsplit=2)[1:]
            out.extend(table(words[0], words[1] if len(words) > 1 else None))
        else:
            out.append(re.sub(r"\{\{([^}]+)\}\}", cell, line))
    return "\n".join(out) + "\n"


def keep(src, dest):
    """Copy src's result files (KEEP_SUFFIXES, each under KEEP_MAX_BYTES) into dest."""
    if not src.is_dir():
        raise Missing(f"{src}: not a folder")
    files = sorted(
        f
        for f in src.iterdir()
        if f.is_file()
        and (
            f.suffix in KEEP_SUFFIXES
            or (f.suffix == ".png" and f.name.startswith(KEEP_FIGURE_PREFIX))
        )
    )
    if not files:
        raise Missing(f"{src}: no *.csv, *.json or *.toml result files")
    for f in files:
        if f.stat().st_size > KEEP_MAX_BYTES:
            raise Missing(f"{f}: {f.stat().st_size} bytes, larger than a result file should be")
    dest.mkdir(parents=True, exist_ok=True)
    for f in files:
        target = dest / f.name
        if target.is_file() and target.read_bytes() != f.read_bytes():
            print(f"results.py: replacing {target}", file=sys.stderr)
        tmp = target.with_name(target.name + ".tmp")
        tmp.write_bytes(f.read_bytes())
        tmp.replace(target)
    print(f"kept {len(files)} file(s) of {src} in {dest}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--template", default=ROOT / "docs/results.in.md", type=Path)
    ap.add_argument("--out", default=ROOT / "docs/results.md", type=Path)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--keep", nargs=2, type=Path, metavar=("RUN_DIR", "DEST"))
    args = ap.parse_args()
    if args.keep:
        try:
            keep(*args.keep)
        except (Missing, OSError) as e:
            print(f"results.py: --keep: {e}", file=sys.stderr)
            return 1
        return 0
    try:
        text = render(args.template.read_text(), args.out.resolve().parent)
    except (Missing, OSError, KeyError, ValueError) as e:
        print(f"results.py: {args.template}: {e}", file=sys.stderr)
        return 1
    if args.check:
        old = args.out.read_text() if args.out.is_file() else ""
        if old == text:
            return 0
        for i, (a, b) in enumerate(zip(old.splitlines(), text.splitlines()), 1):
            if a != b:
                print(f"results.py: {args.out}:{i} is stale:\n  {a}\n  {b}", file=sys.stderr)
                break
        else:
            print(f"results.py: {args.out} differs in length", file=sys.stderr)
        return 1
    tmp = args.out.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
