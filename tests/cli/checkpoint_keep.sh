#!/usr/bin/env bash
# output.checkpoint_keep = 2 keeps the newest two checkpoints, numbered by step; a stale *.h5.tmp
# is removed at the start; --restart DIR skips a damaged newest checkpoint, saying so, and
# continues from the one before; a directory with none readable is refused (exit 2).
# Usage: checkpoint_keep.sh GRAINFLOW CASE OUT   (CASE: a checkpoint every 250 steps)
set -u
grainflow=$1 case_file=$2 out=$3
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf "$out" && mkdir -p "$out/run"
# The case, 1250 steps, with checkpoint_keep = 2.
sed -e 's/^end = .*/end = 0.01/' -e 's/^\(checkpoint_interval = .*\)/\1\ncheckpoint_keep = 2/' \
  "$case_file" > "$out/case.toml"
grep -q '^checkpoint_keep = 2' "$out/case.toml" || fail "the case has no checkpoint_interval"
touch "$out/run/checkpoint-000000000999.h5.tmp"
"$grainflow" run "$out/case.toml" -o "$out/run" > "$out/run.log" 2>&1 || fail "run: $(cat "$out/run.log")"
[[ -e $out/run/checkpoint-000000000999.h5.tmp ]] && fail "the stale .tmp was not removed"
grep -q "removed $out/run/checkpoint-000000000999.h5.tmp" "$out/run.log" || fail "no line about the stale .tmp"
kept=$(cd "$out/run" && ls checkpoint-*.h5 | tr '\n' ' ')
[[ $kept == "checkpoint-000000001000.h5 checkpoint-000000001250.h5 " ]] || fail "kept: $kept"

# The newest damaged: --restart DIR skips it and continues from step 1000 to the end.
truncate -s 2000 "$out/run/checkpoint-000000001250.h5"
"$grainflow" run "$out/case.toml" -o "$out/rest" --restart "$out/run" > "$out/rest.log" 2>&1 \
  || fail "restart from the directory: $(cat "$out/rest.log")"
grep -q "restart: skipped $out/run/checkpoint-000000001250.h5: truncated or damaged" "$out/rest.log" \
  || fail "no line naming the skipped checkpoint: $(cat "$out/rest.log")"
grep -q "continuing from the newest readable checkpoint, $out/run/checkpoint-000000001000.h5 (step 1000)" \
  "$out/rest.log" || fail "not continued from step 1000: $(cat "$out/rest.log")"
grep -q '"steps": 1250' "$out/rest/summary.json" || fail "the restart did not reach step 1250"

# None readable: refused with exit 2, naming the directory.
mkdir -p "$out/empty" && echo "not HDF5" > "$out/empty/checkpoint.h5"
"$grainflow" run "$out/case.toml" -o "$out/none" --restart "$out/empty" > "$out/none.log" 2>&1
code=$?
(( code == 2 )) || fail "a directory with no readable checkpoint: exit $code, expected 2"
grep -q "grainflow: error: --restart $out/empty: no readable checkpoint in the directory (skipped $out/empty/checkpoint.h5: not a grainflow checkpoint" \
  "$out/none.log" || fail "message: $(cat "$out/none.log")"
echo "kept $kept; skipped the damaged one; refused an empty directory"
