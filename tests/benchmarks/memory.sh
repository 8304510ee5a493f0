#!/usr/bin/env bash
# Memory per particle: the closing "memory:" line of grainflow runs on the 100k hopper's
# discharge window (1 and 2 ranks) and on a 2 000 000-sphere bed (2 ranks).
# Usage: tests/benchmarks/memory.sh [BUILD_DIR] [WORK]
# WORK is peers_window.sh's work directory (default BUILD_DIR/peers_window); the 100k window
# needs its prepared state (STAGES=prepare SIZES=100000 tests/benchmarks/peers_window.sh) and
# is skipped, with a note, without it. A benchmark, not a test: it prints, it never fails on a
# number.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "${1:-$here/../../build}" && pwd)
work=${2:-$build/peers_window}
grainflow=$build/insitu/grainflow
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

report() {  # report LABEL OUTPUT_DIR
  local line
  line=$(grep '^memory:' "$2.log" || true)
  printf '%-34s %s\n' "$1" "${line:-no memory line (see $2.log)}"
}

window=$work/cases/window_100000.toml
state=$work/grainflow_100000_window.h5
if [[ -f $window && -f $state ]]; then
  for np in 1 2; do
    mpirun --oversubscribe -np "$np" "$grainflow" run "$window" -o "$out/w$np" \
      --restart "$state" >"$out/w$np.log"
    report "100k window, $np rank(s):" "$out/w$np"
  done
else
  echo "100k window: skipped ($state or $window missing; run peers_window.sh's prepare stage)"
fi
mpirun --oversubscribe -np 2 "$grainflow" run "$here/settle_2m.toml" -o "$out/bed" >"$out/bed.log"
report "2 000 000-sphere bed, 2 ranks:" "$out/bed"
