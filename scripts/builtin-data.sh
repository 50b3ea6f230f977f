# Sourced by scripts/preset.sh and scripts/table.sh: the built-in procedural data the shipped
# synth-* configs name, made the same way by both.

# preset_shapes CATEGORY: how many shapes a preset's data holds (PRESET_SHAPES overrides).
# Chairs 5 000: on 2 000 the chair preset's blended MA stayed at 88.35 ± 0.14 over three seeds,
# on 5 000 × 40 epochs it reaches the target (docs/training.md sections 14, 19, 20).
preset_shapes() {
  case "$1" in
    chair) echo "${PRESET_SHAPES:-5000}" ;;
    *) echo "${PRESET_SHAPES:-2000}" ;;
  esac
}

# make_data BIN CATEGORY COUNT WORK: COUNT procedural shapes (synth --seed 0) in PartNet's
# layout in WORK/partnet, prepared at 256 points a part into WORK/prep. Shapes already made are
# reused (prepare skips what it has), but never a WORK/partnet of another size: that one is
# refused with what to do, since mixing it in would change the splits silently.
make_data() {
  local bin=$1 category=$2 count=$3 work=$4 have
  if [ -d "$work/partnet" ]; then
    have=$(find "$work/partnet" -mindepth 1 -maxdepth 1 -type d ! -name train_val_test_split | wc -l)
    if [ "$have" -ne "$count" ]; then
      echo "$work/partnet holds $have shapes, not the $count this needs: move it away (the" \
        "prepared $work/prep with it) or set PRESET_SHAPES=$have" >&2
      return 1
    fi
  else
    "$bin/fit-data" synth --category "$category" --count "$count" --seed 0 --out "$work/partnet"
  fi
  "$bin/fit-data" prepare --partnet "$work/partnet" --category "$category" --out "$work/prep" --points 256
}
