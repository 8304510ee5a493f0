#!/usr/bin/env bash
# Short windows of a discharge, restarted from its checkpoints, for the scaling model
# (docs/figures/speedup.py --fit, --check, --measured): for each time after the gate's opening,
# the checkpoint nearest it; for each rank count, a run of WINDOW_S from it with MODE planes
# (tests/benchmarks/window_case.py). Repeats are interleaved (every rank count once, then again).
#
# Usage: tests/benchmarks/scaling_windows.sh BUILD CASE STATES_DIR OUT MODE "RANKS" "TIMES"
#                                             [REPEATS] [WINDOW_S]
#   BUILD       the build directory (BUILD/insitu/grainflow)
#   CASE        the discharge's case file; STATES_DIR its run (summary.json, checkpoint-*.h5)
#   MODE        static | dynamic;  RANKS  e.g. "8 16";  TIMES  s after opening, e.g. "0.2 0.7"
#   REPEATS     default 1;  WINDOW_S  default 0.006 (200 steps of 30 us)
# With GRID=PX,PY,PZ in the environment (its product the one rank count), a grid of boxes
# instead of slabs. Each run goes to OUT/MODE[_gGRID]_tT_npN_rK/; ranks beyond the cores are
# oversubscribed (the model
# reads thread CPU time, a fair measure of each rank's work even then).
set -euo pipefail
build=$1 case=$2 states=$3 out=$4 mode=$5 ranks=$6 times=$7 repeats=${8:-1} window=${9:-0.006}
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3  # Debian's, with h5py (a pyenv python3 may come first on PATH)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$out"
opened=$($py -c 'import json, sys; print(json.load(open(sys.argv[1]))["gate_open_time_s"])' \
  "$states/summary.json")
for t in $times; do
  checkpoint=$($py - "$states" "$opened" "$t" <<'PY'
import glob, os, sys, h5py
states, opened, after = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
found = []
for path in glob.glob(os.path.join(states, "checkpoint-*.h5")):
    with h5py.File(path, "r") as f:
        found.append((abs(float(f.attrs["time_s"]) - opened - after), path))
if not found:
    sys.exit(f"{states}: no checkpoint-*.h5")
print(min(found)[1])
PY
)
  tag=$mode${GRID:+_g${GRID//,/x}}
  window_case="$out/window_${tag}_t$t.toml"
  $py "$here/window_case.py" "$case" "$checkpoint" "$mode" "$window" "$window_case" \
    ${GRID:+--grid "$GRID"}
  for k in $(seq "$repeats"); do
    for n in $ranks; do
      dir="$out/${tag}_t${t}_np${n}_r$k"
      echo "$(date +%T) $dir from $(basename "$checkpoint")"
      mpirun -np "$n" --oversubscribe "$build/insitu/grainflow" run "$window_case" -o "$dir" \
        --restart "$checkpoint" > "$dir.log" 2>&1 || { tail -5 "$dir.log"; exit 1; }
      grep '^done' "$dir.log" || true
    done
  done
done
