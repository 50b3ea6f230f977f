#!/usr/bin/env python3
"""Finds a finished run of the same training as a table's variant, so that scripts/table.sh
copies its results instead of training it again (Table 4's `concat-both`, Table 5's
`all-terms`, Table 6's `multi-task` and Table 7's `layers-3` are Table 2's `fit`: the same
config, the same seed).

    scripts/twin.py --fit-train BIN --want WANT.toml --devices D --ks 1,2 --toolkits original
                    [--into RUN --name NAME] [--checkpoint] CANDIDATE…

WANT.toml is `fit-train --print-config` of the variant (every default written out). A
candidate is a twin when
  - `fit-train --print-config --config CANDIDATE/config.toml` equals WANT.toml in every
    setting but train.out and the evaluation's eval.ks and eval.toolkits (the other [eval]
    settings, its seed and batch size, choose and pad the test samples, so they count);
  - it trained on the same devices (its variant.json's `devices`, `cpu` when absent: two
    workers draw other dropout masks than one device);
  - its eval/table1-test.json has a row for every k in --ks and toolkit in --toolkits.
The first twin's folder is printed (nothing when there is none). With --into, its result files
(its own and eval/'s, by `results.py`'s `keep`, as table.sh keeps them) are copied into RUN and
its variant.json is written for NAME with `twin_of` naming the candidate (its seconds and
commit stay those of the run that trained).

With --checkpoint the twin is wanted for its weights, to be evaluated again (Table 3 scores
Table 1's runs at k = 2 by pair kind; table.sh also asks for it when no twin was evaluated at
the table's k and toolkits, as Fig. 3(a)'s `self-attn-m2-20` is Table 2's `fit` on both
toolkits): instead of the evaluation's rows, a candidate needs its
checkpoints (`checkpoint/model-*.bpk`; gone with runs/, kept results/ have none) and a finished
training (its variant.json, which table.sh writes after the evaluation); --into copies only its
own result files, not eval/'s (table.sh then evaluates into RUN/eval and writes RUN's
variant.json over the copied one). Standard library only.
"""

import argparse
import contextlib
import json
import subprocess
import sys
import tomllib
from pathlib import Path

from results import keep

# Settings that do not change what a run trained or which test samples it was scored on.
IGNORED = {("train", "out"), ("eval", "ks"), ("eval", "toolkits")}


def training(config):
    """The config without the IGNORED settings."""
    return {
        section: {k: v for k, v in values.items() if (section, k) not in IGNORED}
        if isinstance(values, dict)
        else values
        for section, values in config.items()
    }


def printed(fit_train, path):
    """`fit-train --print-config` of a run's config.toml, parsed; None if it does not parse
    (a run of an older config format is then no twin)."""
    out = subprocess.run(
        [fit_train, "--print-config", "--config", str(path)],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        return None
    return tomllib.loads(out.stdout)


def covers(table, ks, toolkits):
    try:
        rows = json.loads(table.read_text())
    except (OSError, ValueError):
        return False
    have = {(int(r["k"]), r["group"]) for r in rows if isinstance(r, dict) and "k" in r}
    return all((k, t) in have for k in ks for t in toolkits)


def devices_of(run):
    try:
        return json.loads((run / "variant.json").read_text()).get("devices", "cpu")
    except (OSError, ValueError):
        return "cpu"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit-train", required=True)
    ap.add_argument("--want", required=True, type=Path)
    ap.add_argument("--devices", default="cpu")
    ap.add_argument("--ks", required=True)
    ap.add_argument("--toolkits", required=True)
    ap.add_argument("--into", type=Path)
    ap.add_argument("--name")
    ap.add_argument("--checkpoint", action="store_true")
    ap.add_argument("candidates", nargs="*", type=Path)
    args = ap.parse_args()
    want = training(tomllib.loads(args.want.read_text()))
    ks = [int(k) for k in args.ks.split(",")]
    toolkits = args.toolkits.split(",")
    for cand in args.candidates:
        if args.into and cand.resolve() == args.into.resolve():
            continue
        if not (cand / "config.toml").is_file():
            continue
        if args.checkpoint:
            if not (cand / "variant.json").is_file() or not any(
                (cand / "checkpoint").glob("model-*.bpk")
            ):
                continue
        elif not covers(cand / "eval" / "table1-test.json", ks, toolkits):
            continue
        if devices_of(cand) != args.devices:
            continue
        config = printed(args.fit_train, cand / "config.toml")
        if config is None or training(config) != want:
            continue
        if args.into:
            # The result files as table.sh keeps them (variant.json written again below, or
            # by table.sh after its evaluation with --checkpoint). Its "kept …" lines go to
            # stderr: stdout is the twin's folder alone.
            with contextlib.redirect_stdout(sys.stderr):
                keep(cand, args.into)
                if not args.checkpoint:
                    keep(cand / "eval", args.into / "eval")
        if args.into and not args.checkpoint:
            meta = {}
            if (cand / "variant.json").is_file():
                meta = json.loads((cand / "variant.json").read_text())
            meta.update({"variant": args.name, "twin_of": str(cand)})
            meta.setdefault("devices", args.devices)
            tmp = args.into / "variant.json.tmp"
            tmp.write_text(json.dumps(meta) + "\n")
            tmp.replace(args.into / "variant.json")
        print(cand)
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
