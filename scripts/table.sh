#!/usr/bin/env bash
# One command per table of the paper's comparisons: trains every variant the table needs (the
# same fit-train binary, switches set with --set), evaluates each with fit-eval, and prints the
# table (Markdown) with a CSV beside it, via `fit-eval --compare`.
#
#   scripts/table.sh TABLE [--config FILE] [--epochs N] [--seeds N] [--k LIST] [--out DIR] [--only a,b] [--set K=V]… [--devices LIST] [--jobs N] [--force]
#
#   TABLE      1   FiT on the config's data (use a preset: --config configs/synth-table.toml)
#                                                               (k = 1, 2, 3, 5; both toolkits)
#              2   baselines: FiT against the references (random, drawn once per seed
#                  with --seeds; oracle)                                       (k = 1, original)
#              3   Table 1's runs at k = 2, identical / non-identical missing pairs (both
#                  toolkits; Table 1's trainings of OUT evaluated again when their
#                  checkpoints are there, else trained: use Table 1's --config and --seeds)
#              4   pose concatenation: none / encoder / memory / both              (k = 1, original)
#              5   loss terms: all, and without L_t, L_r, L_s, L_sym in turn       (k = 1, original)
#              6   tasks: part match only (the selection terms L_c, L_rank alone), pose only
#                  (no L_c, no L_rank; the parts known), multi-task, and all-correct labels
#                  instead of bipartite matching                                   (k = 1, original)
#              7   encoder = decoder layers 1…6                                    (k = 1, original)
#              3a  decoder self-attention on / off × m2 = 0, 10, 20 negatives      (k = 1, both toolkits)
#   --config   base config (default configs/quickstart.toml; its procedural data is made and
#              prepared first if missing, as scripts/quickstart.sh does)
#   --epochs   train.epochs for every variant (default: the config's)
#   --k        the k values evaluated (default: the table's; e.g. --k 1,2,3 where no test
#              shape has more than 5 parts)
#   --seeds    train every variant with train.seed = 0 … N−1 (runs VARIANT-seedS) and report
#              mean ± sample std over the seeds (fit-eval --compare --over-seeds); the test
#              samples (eval.seed) stay the same for every seed
#   --out      where the runs and the table go (default runs/tables); finished variants (with
#              an evaluation in OUT, or kept in results/, below) are reused unless --force;
#              interrupted ones are resumed; a variant whose training another table of OUT
#              has finished (the same effective config, seed and devices: a full-model row)
#              is copied from it when it was evaluated at this table's k and toolkits, else
#              its checkpoint, when still there, is evaluated again (scripts/twin.py)
#   --only     train and evaluate only these variants (names as printed); the others join the
#              table if they finished earlier (in OUT or results/), and are left out if not
#   --set      an extra override for every variant (repeatable)
#   --devices  fit-train's --devices for every variant (e.g. cpu:0,cpu:1: two CPU workers, as
#              scripts/quickstart.sh trains; other dropout masks than one device, so other runs)
#   --jobs     train and evaluate N variants at a time (default 1), each with RAYON_NUM_THREADS
#              = cores / N unless it is set; the numbers do not depend on it. Two at a time on
#              2 cores: about 1.6x the throughput of one at the quickstart's size
#              (docs/performance.md); each variant's time is then that of runs sharing the
#              machine (variant.json and meta.json record jobs)
#
# Output: OUT/tableT/VARIANT/ (a fit-train run with its eval/), OUT/tableT/compare-table1-test.csv
# (one row per run and seed; table3-test for Table 3), with --seeds
# OUT/tableT/seeds-table1-test.csv (mean and std per variant), for Fig. 3a
# OUT/table3a/fig3a-test.png (the paper's plot: MA and PA against m2, mean ± std over the
# seeds), OUT/tableT/meta.json (command, commit, config, seconds of the call and of the
# variants, each variant's own in OUT/tableT/VARIANT/variant.json: what scripts/results.py
# cites), and the Markdown table on stdout. For an OUT under runs/, those result files are also
# copied to results/ (runs/X → results/X, `scripts/results.py --keep`), which is in the
# repository and which docs/results.in.md names, and so is each variant's evaluation
# (results/X/tableT/VARIANT/: metrics.csv, config.toml, eval/table1-test.*) as it finishes: a
# later call, from a clean checkout, reuses those instead of training them again.
set -euo pipefail
cd "$(dirname "$0")/.."

table="${1:-}"
[ -n "$table" ] || { sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0" >&2; exit 2; }
shift
config=configs/quickstart.toml epochs="" seeds="" out=runs/tables only="" force=0 kset="" jobs=1
devices=""
# As typed, an argument with characters the shell reads quoted (`printf %q`), so that
# meta.json's command runs again as is.
command="scripts/table.sh $table"
for a in "$@"; do
  if [[ "$a" =~ ^[A-Za-z0-9_./,=:+-]*$ ]]; then command+=" $a"; else command+=" $(printf %q "$a")"; fi
done
# $1 as the body of a JSON string (backslashes and double quotes escaped): the command and the
# paths come from the user, and `--set k='"v"'` puts quotes in them.
json_escape() { local s=${1//\\/\\\\}; printf '%s' "${s//\"/\\\"}"; }
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --config) config="$2"; shift ;;
    --epochs) epochs="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --k) kset="$2"; shift ;;
    --out) out="$2"; shift ;;
    --only) only="$2"; shift ;;
    --set) extra+=(--set "$2"); shift ;;
    --jobs) jobs="$2"; shift ;;
    --devices) devices="$2"; shift ;;
    --force) force=1 ;;
    *) echo "table.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "table.sh: --jobs wants a positive number, not '$jobs'" >&2; exit 2; }

# Variants: "name|override override …" (overrides are --set values; none = the config as is).
# fit-eval's --table: 3 splits k = 2 by pair kind and writes table3-test.*, else table1-test.*.
ks=1 toolkits=original refs="" evaltable=1
case "$table" in
  1) variants=("fit|") ks=1,2,3,5 toolkits=original,blended ;;
  3) variants=("fit|") ks=2 toolkits=original,blended evaltable=3 ;;
  2) variants=("fit|model.kind=fit" "global-feature|model.kind=global_feature"
               "complement|model.kind=complement" "dgl|model.kind=dgl") refs="random oracle" ;;
  4) variants=("concat-none|model.pose_concat=none" "concat-encoder|model.pose_concat=encoder"
               "concat-memory|model.pose_concat=memory" "concat-both|model.pose_concat=both") ;;
  5) variants=("all-terms|" "no-L_t|loss.translation=0" "no-L_r|loss.rotation=0"
               "no-L_s|loss.shape=0" "no-L_sym|loss.symmetry=0") ;;
  6) no_pose="loss.translation=0 loss.rotation=0 loss.shape=0 loss.symmetry=0"
     no_pose+=" loss.rotation_matrix=0"
     variants=("part-match|$no_pose"
               "pose-pred|loss.classification=0 loss.ranking=0 eval.known_parts=true"
               "multi-task|" "multi-task-all-correct|loss.labels=all_correct") ;;
  7) variants=()
     for n in 1 2 3 4 5 6; do variants+=("layers-$n|model.encoder_layers=$n model.decoder_layers=$n"); done ;;
  3a) toolkits=original,blended variants=()
      for m2 in 0 10 20; do
        variants+=("self-attn-m2-$m2|model.decoder_self_attention=true train.negatives=$m2"
                   "no-self-attn-m2-$m2|model.decoder_self_attention=false train.negatives=$m2")
      done ;;
  *) echo "table.sh: no table '$table' (1, 2, 3, 4, 5, 6, 7 or 3a)" >&2; exit 2 ;;
esac
[ -n "$kset" ] && ks="$kset"

cargo build --release --quiet -p fit-data -p fit-train
bin=target/release
prep=$(sed -n 's/^prep *= *"\(.*\)"/\1/p' "$config" | head -1)
# The built-in data a shipped config names, made as scripts/quickstart.sh / preset.sh make it.
source scripts/builtin-data.sh
case "$config" in
  configs/synth-*.toml)
    category="${config#configs/synth-}" category="${category%.toml}"
    make_data "$bin" "$category" "$(preset_shapes "$category")" "$(dirname "$prep")" ;;
  configs/quickstart.toml)
    [ -f "$prep/test/manifest.json" ] \
      || make_data "$bin" chair "${QUICKSTART_SHAPES:-1200}" "$(dirname "$prep")" ;;
  *)
    [ -f "$prep/test/manifest.json" ] \
      || { echo "table.sh: $prep (data.prep of $config) is not prepared" >&2; exit 1; } ;;
esac

# Variants side by side share the cores: each gets its part of them (flex and the k-d trees
# run on rayon's pool; the results do not depend on its size).
if [ "$jobs" != 1 ] && [ -z "${RAYON_NUM_THREADS:-}" ]; then
  cores=$(nproc)
  export RAYON_NUM_THREADS=$(( cores / jobs > 0 ? cores / jobs : 1 ))
fi
commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- crates configs scripts || commit="$commit (uncommitted changes)"
dir="$out/table$table"
mkdir -p "$dir"
# For an OUT under runs/, the result files are kept in the repository's results/ (runs/X →
# results/X): the table's, and each variant's as soon as it is evaluated.
kept=""
case "$dir" in runs/*) kept="results/${dir#runs/}" ;; esac
# Trains one variant (fit-train's arguments after NAME RUN TRAINED) into RUN, evaluates it,
# writes its variant.json and keeps its result files; run in the background by --jobs. With
# TRAINED another finished run of the same training (Table 3's twin), nothing is trained:
# TRAINED's checkpoint is evaluated into RUN/eval.
run_variant() {
  local name="$1" run="$2" trained="$3" t0 t1 train_seconds twin_of=""
  shift 3
  if [ "$trained" = "$run" ]; then
    "$bin/fit-train" "$@"
  else
    twin_of=", \"twin_of\": \"$(json_escape "$trained")\""
  fi
  t0=$(date +%s)
  "$bin/fit-eval" --quiet --config "$config" --checkpoint "$trained" --out "$run/eval" \
    --table "$evaltable" --k "$ks" --toolkit "$toolkits" >/dev/null
  t1=$(date +%s)
  # The training's time is its epochs' own (metrics.csv), so that a run resumed over several
  # calls counts every epoch once and a wait between them not at all.
  train_seconds=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") c = i; next }
    c { s += $c } END { printf "%d", s + 0.5 }' "$trained/metrics.csv")
  echo "== $name: $train_seconds s of training, $(( t1 - t0 )) s of evaluation" >&2
  printf '{"variant": "%s", "seconds": %s, "train_seconds": %s, "eval_seconds": %s, "jobs": %s, "devices": "%s", "commit": "%s", "finished": "%s"%s}\n' \
    "$name" "$(( train_seconds + t1 - t0 ))" "$train_seconds" "$(( t1 - t0 ))" "$jobs" "$(json_escape "${devices:-cpu}")" "$commit" \
    "$(date -u +%FT%TZ)" "$twin_of" > "$run/variant.json.tmp"
  mv "$run/variant.json.tmp" "$run/variant.json"
  # Kept at once (metrics.csv, config.toml, variant.json, eval/table1-test.*), so that a table
  # whose call ends half-way continues from its finished variants even when runs/ is gone.
  if [ -n "$kept" ]; then
    python3 scripts/results.py --keep "$run" "$kept/$name" >&2
    python3 scripts/results.py --keep "$run/eval" "$kept/$name/eval" >&2
  fi
}

# The first finished run of OUT (or its kept results/) with the training of the variant the
# loop is at ($want: its --print-config; $run, $name), by scripts/twin.py; extra arguments go
# to twin.py (--checkpoint). Prints its folder, or nothing.
find_twin() {
  python3 scripts/twin.py --fit-train "$bin/fit-train" --want "$want" "$@" \
    --devices "${devices:-cpu}" --ks "$ks" --toolkits "$toolkits" --into "$run" \
    --name "$name" "$out"/table*/*/ ${kept:+"results/${out#runs/}"/table*/*/}
}

runs=() missing="" failed=0 pids=()
start=$(date +%s)
# One run per variant, or one per variant and seed with --seeds.
expanded=()
for v in "${variants[@]}"; do
  if [ -z "$seeds" ]; then expanded+=("$v"); continue; fi
  for ((s = 0; s < seeds; s++)); do
    expanded+=("${v%%|*}-seed$s|${v#*|} train.seed=$s")
  done
done
for v in "${expanded[@]}"; do
  name="${v%%|*}" sets="${v#*|}"
  wanted=1
  if [ -n "$only" ] && ! [[ ",$only," == *",${name%-seed*},"* || ",$only," == *",$name,"* ]]; then wanted=0; fi
  run="$dir/$name"
  # A variant that --only leaves out is neither trained nor evaluated, but joins the table
  # when it finished earlier (a table grows by whole variants across calls).
  reuse=0
  [ "$force" = 0 ] || [ "$wanted" = 0 ] && reuse=1
  if [ "$reuse" = 1 ] && [ -f "$run/eval/table$evaltable-test.json" ]; then
    echo "== $name: finished earlier, reused" >&2
    runs+=("$run")
    continue
  fi
  if [ "$reuse" = 1 ] && [ -n "$kept" ] && [ -f "$kept/$name/eval/table$evaltable-test.json" ]; then
    echo "== $name: finished in an earlier call, its evaluation reused from $kept/$name" >&2
    runs+=("$kept/$name")
    continue
  fi
  [ "$wanted" = 1 ] || { missing="${missing:+$missing,}$name"; continue; }
  runs+=("$run")
  args=(--quiet --config "$config" --set "train.out=\"$run\"")
  [ -n "$epochs" ] && args+=(--set "train.epochs=$epochs")
  for s in $sets; do args+=(--set "$s"); done
  args+=("${extra[@]}")
  [ -n "$devices" ] && args+=(--devices "$devices")
  resume=()
  if [ "$force" = 0 ] && ls "$run"/checkpoint/model-*.bpk >/dev/null 2>&1; then resume=(--resume); fi
  # The same training finished for another table of OUT (a table's full-model row is another
  # table's: Table 2's `fit` is Table 4's `concat-both`, Table 5's `all-terms`, …): the same
  # effective config, seed and devices. When it was evaluated at this table's k and toolkits,
  # its result files are copied (variant.json names it as `twin_of`), not trained again;
  # otherwise, when its checkpoint is still there, that checkpoint is evaluated again (Table
  # 3 always, and Fig. 3(a)'s `self-attn-m2-20`, Table 2's `fit` on both toolkits).
  trained="$run"
  if [ "$force" = 0 ] && [ ${#resume[@]} = 0 ]; then
    want=$(mktemp)
    "$bin/fit-train" --print-config "${args[@]}" > "$want"
    twin="" evaluate_twin=1
    if [ "$evaltable" = 1 ]; then
      twin=$(find_twin)
      if [ -n "$twin" ]; then evaluate_twin=0; fi
    fi
    if [ -z "$twin" ]; then twin=$(find_twin --checkpoint); fi
    rm -f "$want"
    if [ -n "$twin" ] && [ "$evaluate_twin" = 1 ]; then
      echo "== $name: the same training as $twin (config, seed, devices): its checkpoint evaluated" >&2
      trained="${twin%/}"
    elif [ -n "$twin" ]; then
      echo "== $name: the same training as $twin (config, seed, devices): its results copied" >&2
      if [ -n "$kept" ]; then
        python3 scripts/results.py --keep "$run" "$kept/$name" >&2
        python3 scripts/results.py --keep "$run/eval" "$kept/$name/eval" >&2
      fi
      continue
    fi
  fi
  [ "$trained" = "$run" ] && echo "== $name: fit-train ${sets:-(config as is)} ${resume[*]}" >&2
  [ "$force" = 1 ] && rm -rf "$run"
  if [ "$jobs" = 1 ]; then
    run_variant "$name" "$run" "$trained" "${args[@]}" "${resume[@]}"
  else
    # At most $jobs at a time; each one's status is collected by its pid once all have ended.
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
    run_variant "$name" "$run" "$trained" "${args[@]}" "${resume[@]}" &
    pids+=($!)
  fi
done
for p in "${pids[@]}"; do wait "$p" || failed=1; done
[ "$failed" = 0 ] || { echo "table.sh: a variant failed (its messages are above)" >&2; exit 1; }
# The references are not trained. With --seeds, random draws its scores once per seed
# (`--random-seed S`, on the same samples as every row) as random-seedS, so that its row has the
# seeds' mean ± std too; the oracle is deterministic and runs once.
for r in $refs; do
  if [ "$r" = random ] && [ -n "$seeds" ]; then
    for ((s = 0; s < seeds; s++)); do
      "$bin/fit-eval" --quiet --config "$config" --baseline random --random-seed "$s" --k "$ks" --toolkit "$toolkits" --out "$dir/random-seed$s" >/dev/null
      runs+=("$dir/random-seed$s/table1-test.json")
    done
    continue
  fi
  "$bin/fit-eval" --quiet --config "$config" --baseline "$r" --k "$ks" --toolkit "$toolkits" --out "$dir/$r" >/dev/null
  runs+=("$dir/$r/table1-test.json")
done
fig=()
[ "$table" = 3a ] && fig=(--fig3a "$dir/fig3a-test.png")
"$bin/fit-eval" --compare "${runs[@]}" --out "$dir" --table "$evaltable" "${fig[@]}"
[ -n "$seeds" ] && "$bin/fit-eval" --compare "${runs[@]}" --out "$dir" --table "$evaltable" --over-seeds
seconds=$(( $(date +%s) - start ))
# What the results page cites: the command, the code it ran, the time of this call (runs
# reused from an earlier call count 0 s here) and of every variant as it ran (each one's
# variant.json: training and evaluation, with the commit it ran at).
variant_seconds=0 commits=""
for r in "${runs[@]}"; do
  [ -f "$r/variant.json" ] || continue
  variant_seconds=$(( variant_seconds + $(sed -n 's/.*"seconds": \([0-9]*\).*/\1/p' "$r/variant.json") ))
  c=$(sed -n 's/.*"commit": "\([^"]*\)".*/\1/p' "$r/variant.json")
  [[ ",$commits," == *",$c,"* ]] || commits="${commits:+$commits,}$c"
done
printf '{"table": "%s", "command": "%s", "commit": "%s", "config": "%s", "seeds": %s, "only": "%s", "missing": "%s", "jobs": %s, "seconds": %s, "variant_seconds": %s, "variant_commits": "%s", "finished": "%s"}\n' \
  "$table" "$(json_escape "$command")" "$commit" "$(json_escape "$config")" "${seeds:-1}" "$(json_escape "$only")" "$missing" "$jobs" "$seconds" "$variant_seconds" "$commits" "$(date -u +%FT%TZ)" > "$dir/meta.json.tmp"
mv "$dir/meta.json.tmp" "$dir/meta.json"
# The result files (not the checkpoints) go into the repository's results/, where
# docs/results.in.md reads them: runs/X is kept as results/X.
[ -n "$kept" ] && python3 scripts/results.py --keep "$dir" "$kept" >&2
echo "table $table: $seconds s; runs in $dir" >&2
