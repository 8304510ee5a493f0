#!/usr/bin/env bash
# Parallel throughput and load balance on a settling bed of 20 000 spheres (slabs along z).
# Usage: tests/benchmarks/parallel_scaling.sh [BUILD_DIR] [REPETITIONS]
# Prints particle-steps/s at 1 and 2 ranks (median of REPETITIONS, interleaved), the parallel
# efficiency, and the imbalance (max / mean compute time over ranks) with static and dynamic
# planes at 4 oversubscribed ranks: the summary's final value and the mean over the run's
# diagnostics; and what reproducible mode costs at 2 ranks. A benchmark, not a test: it never
# fails on a timing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../../build}
reps=${2:-3}
grainflow=$build/insitu/grainflow
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

sed 's/^mode = "dynamic"/mode = "static"/' "$here/settle_20k.toml" >"$work/static.toml"
cp "$here/settle_20k.toml" "$work/dynamic.toml"
sed 's/^check_interval_steps = 100/check_interval_steps = 100\nreproducible = true/' \
  "$here/settle_20k.toml" >"$work/reproducible.toml"

field() { sed -n "s/.*\"$2\": \([0-9.e+-]*\).*/\1/p" "$1/summary.json"; }
median() { sort -g | awk '{v[NR]=$1} END {print (NR%2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
# Mean of the imbalance column of diagnostics.csv, skipping the row of step 0.
mean_imbalance() {
  awk -F, 'NR==1 {for (i=1;i<=NF;i++) if ($i=="imbalance") c=i; next}
           $1>0 {s+=$c; n++} END {printf "%.3f", n ? s/n : 1}' "$1/diagnostics.csv"
}
run() {  # run RANKS CASE OUT
  mpirun --oversubscribe -n "$1" "$grainflow" run "$2" --output "$3" >"$3.log"
}

declare -A rates
for r in $(seq 1 "$reps"); do  # repetitions outermost, so drifts in machine load hit all alike
  for np in 1 2; do
    run "$np" "$work/dynamic.toml" "$work/np$np"
    x=$(field "$work/np$np" particle_steps_per_second)
    echo "run $r, $np rank(s): $x particle-steps/s"
    rates[$np]+="$x "
  done
done
r1=$(echo "${rates[1]}" | tr ' ' '\n' | grep . | median)
r2=$(echo "${rates[2]}" | tr ' ' '\n' | grep . | median)
echo "median, 1 rank:  $r1 particle-steps/s"
echo "median, 2 ranks: $r2 particle-steps/s"
awk -v a="$r1" -v b="$r2" 'BEGIN {printf "speed-up %.2f, parallel efficiency %.0f %%\n", b/a, 50*b/a}'

for mode in static dynamic; do
  run 4 "$work/$mode.toml" "$work/np4_$mode"
  echo "4 ranks (oversubscribed), $mode: imbalance final $(field "$work/np4_$mode" imbalance_final)," \
    "mean over the run $(mean_imbalance "$work/np4_$mode"), rebalances" \
    "$(field "$work/np4_$mode" rebalances), $(field "$work/np4_$mode" particle_steps_per_second)" \
    "particle-steps/s"
done

run 2 "$work/reproducible.toml" "$work/np2_reproducible"
x=$(field "$work/np2_reproducible" particle_steps_per_second)
awk -v x="$x" -v b="$r2" \
  'BEGIN {printf "2 ranks, reproducible mode: %.4g particle-steps/s, %.2f of the default mode\n", x, x/b}'
