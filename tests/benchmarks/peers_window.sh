#!/usr/bin/env bash
# grainflow side by side with LIGGGHTS and LAMMPS on the reference hopper's steady-discharge window.
# Usage: tests/benchmarks/peers_window.sh [BUILD_DIR] [REPS] [SIZES]
#   BUILD_DIR  grainflow build (default: build, beside this repo's sources)   REPS  default 3
#   SIZES      default "20000 100000": reference_20k.toml / reference_100k.toml and the peers' N
# Environment:
#   WORK                persistent directory for the starting states, cases and logs
#                       (default BUILD_DIR/peers_window)
#   STAGES              "prepare time" (default), or either alone
#   GRAINFLOW_VARIANTS  grainflow configurations, each npR-MODE-AXIS[-repro] or npR-default (the
#                       case's own [decomposition], untouched); default "np1-dynamic-z
#                       np2-dynamic-z np2-static-x np2-static-z np2-dynamic-x
#                       np1-dynamic-z-repro np2-dynamic-z-repro"
#   LABEL               optional note printed with the tables (e.g. "quiet machine")
#
# prepare (untimed; whatever already exists in WORK is kept, so a second call only times):
#   the peers: ../shared/peers copied to WORK/peers, then its run_all.sh stages init, settle and
#   discharge (LAMMPS and LIGGGHTS side by side), which write lammps/ and liggghts/window_N.restart,
#   the state 0.06 s (2000 steps) after the orifice opens; grainflow: the case run on 2 ranks to
#   the same moment (plug's remove_at + 2000 steps), its checkpoint kept as
#   WORK/grainflow_N_window.h5.
# time: per size, REPS rounds (the repetition loop outermost, so drifts in machine load hit all
#   alike), one run at a time: every grainflow variant restarted from its checkpoint to the case's
#   end, LIGGGHTS np 1 and np 2 (z and x cuts), LAMMPS np 1 and np 2 (rcb), with run_all.sh's
#   window command lines. Throughput is particle-steps/s: grainflow's summary.json
#   (particles x steps / wall time of the stepping loop), the peers' N x steps / "Loop time".
#   Prints one table per size (median, min-max, ratio to LIGGGHTS, 2-rank efficiency) and writes
#   it as markdown to WORK/peers_window_N.md; every run's outputs stay in WORK/series/.
# A benchmark, not a test: it never fails on a timing, but stops (exit 1) when a run fails.
set -euo pipefail

main() {
  here=$(cd "$(dirname "$0")" && pwd)
  repo=$(cd "$here/../.." && pwd)
  build=$(cd "${1:-$repo/build}" 2>/dev/null && pwd) || die "no build directory ${1:-$repo/build}"
  reps=${2:-3}
  sizes=${3:-"20000 100000"}
  work=${WORK:-$build/peers_window}
  stages=${STAGES:-"prepare time"}
  variants=${GRAINFLOW_VARIANTS:-"np1-dynamic-z np2-dynamic-z np2-static-x np2-static-z np2-dynamic-x np1-dynamic-z-repro np2-dynamic-z-repro"}
  grainflow=$build/insitu/grainflow
  peers_src=$repo/../shared/peers
  nopen=2000  # run_all.sh's NOPEN: the peers' restart is written this many steps after opening
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1

  [[ -x $grainflow ]] || die "$grainflow not found: build grainflow first"
  [[ $reps =~ ^[1-9][0-9]*$ ]] || die "REPS must be a positive integer, got '$reps'"
  for s in $stages; do [[ $s == prepare || $s == time ]] || die "unknown stage '$s'"; done
  install_peers
  mkdir -p "$work/cases" "$work/logs"
  work=$(cd "$work" && pwd)
  for n in $sizes; do window_cases "$n"; done
  if has prepare; then
    for n in $sizes; do prepare_peers "$n"; prepare_grainflow "$n"; done
  fi
  if has time; then
    for n in $sizes; do time_size "$n"; done
  fi
}

die() { echo "peers_window.sh: error: $*" >&2; exit 1; }
has() { [[ " $stages " == *" $1 "* ]]; }
stamp() { date -u +%H:%M:%S; }

install_peers() {
  command -v liggghts >/dev/null && command -v lmp >/dev/null && return
  [[ $(id -u) == 0 ]] || die "liggghts/lmp missing: run as root, or apt-get install liggghts lammps"
  echo "installing LIGGGHTS and LAMMPS (Debian packages)"
  apt-get update -qq && apt-get install -y -qq --no-install-recommends liggghts lammps
}

# --- TOML helpers (flat key = value lines, as the case files are written) ---------------------
toml_get() {  # toml_get FILE SECTION KEY: the value, quotes and comment stripped
  awk -v sec="[$2]" -v key="$3" '
    { t = $0; sub(/#.*/, "", t); gsub(/^[ \t]+|[ \t]+$/, "", t) }
    t ~ /^\[/ { insec = (t == sec); next }
    insec && t ~ ("^" key "[ \t]*=") { sub(/^[^=]*=[ \t]*/, "", t); gsub(/"/, "", t); print t; exit }
  ' "$1"
}
toml_set() {  # toml_set FILE SECTION KEY VALUE (VALUE as TOML, e.g. '"z"'; empty: delete the key)
  awk -v sec="[$2]" -v key="$3" -v val="$4" '
    function put() { if (!done && val != "") print key " = " val; done = 1 }
    function flush() { printf "%s", held; held = "" }  # blank lines held back, so a new key
    { t = $0; sub(/#.*/, "", t); gsub(/^[ \t]+|[ \t]+$/, "", t) }  # joins its table
    $0 ~ /^[ \t]*$/ { held = held $0 "\n"; next }
    t ~ /^\[/ { if (insec) put(); flush(); insec = (t == sec); if (insec) seen = 1; print; next }
    insec && t ~ ("^" key "[ \t]*=") { flush(); put(); next }
    { flush(); print }
    END { if (insec) put(); flush(); if (!seen && val != "") { print ""; print sec; print key " = " val } }
  ' "$1" >"$1.tmp"
  mv "$1.tmp" "$1"
}
absolute_files() {  # absolute_files CASE: file = "REL" made absolute (relative to the case's folder)
  awk -v dir="$(cd "$(dirname "$1")" && pwd)" '
    /^[ \t]*file[ \t]*=[ \t]*"[^"\/][^"]*"/ { sub(/"/, "\"" dir "/") } { print }' "$1"
}
calc() { awk "BEGIN { printf \"%.10g\", $1 }"; }

# --- the window of size N, from its case file ---------------------------------------------------
case_of() { echo "$repo/cases/reference_$(($1 / 1000))k.toml"; }
window_cases() {  # sets nothing global; writes WORK/cases/{prepare,window}_N.toml
  local n=$1 case dt open end start nwin
  case=$(case_of "$n")
  [[ -f $case ]] || die "no case file $case for N = $n"
  [[ $(toml_get "$case" particles count) == "$n" ]] || die "$case: particles.count is not $n"
  dt=$(toml_get "$case" time step)
  end=$(toml_get "$case" time end)
  open=$(grep -E '^[ \t]*remove_at[ \t]*=' "$case" | sed 's/.*=[ \t]*\([0-9.eE+-]*\).*/\1/' | sort -g | tail -1)
  [[ -n $open ]] || die "$case: no wall with remove_at (the plug)"
  start=$(calc "$open + $nopen * $dt")
  nwin=$(calc "($end - $start) / $dt + 0.5" | cut -d. -f1)
  nsettle=$(calc "$open / $dt + 0.5" | cut -d. -f1)
  ((nwin > 0)) || die "$case: end $end is not after the window start $start"
  echo "$start $end $nwin $nsettle $dt" >"$work/cases/window_$n.txt"
  absolute_files "$case" >"$work/cases/prepare_$n.toml"
  toml_set "$work/cases/prepare_$n.toml" time end "$start"
  toml_set "$work/cases/prepare_$n.toml" output checkpoint_interval "$start"
  absolute_files "$case" >"$work/cases/window_$n.toml"
  toml_set "$work/cases/window_$n.toml" output checkpoint_interval ""
  for f in prepare window; do
    "$grainflow" check "$work/cases/${f}_$n.toml" -n 2 >"$work/logs/check_${f}_$n.log" 2>&1 ||
      die "grainflow check refused $work/cases/${f}_$n.toml: $(cat "$work/logs/check_${f}_$n.log")"
  done
}
window_info() { read -r w_start w_end w_nwin w_nsettle w_dt <"$work/cases/window_$1.txt"; }

timed_stage() {  # timed_stage NAME LOG COMMAND...: run, log its wall time, fail loudly
  local name=$1 log=$2 t0 rc=0
  shift 2
  echo "$(stamp) prepare: $name (log $log)"
  t0=$(date +%s)
  "$@" >"$log" 2>&1 || rc=$?
  ((rc == 0)) || { tail -n 20 "$log" >&2; die "$name failed (exit $rc); see $log"; }
  printf '%s\t%s\t%d s\n' "$(date -u +%FT%TZ)" "$name" $(($(date +%s) - t0)) | tee -a "$work/logs/prepare_times.tsv"
}

# --- prepare ------------------------------------------------------------------------------------
prepare_peers() {
  local n=$1 p=$work/peers env=() redo=0
  window_info "$n"
  if [[ ! -d $p ]]; then
    [[ -x $peers_src/run_all.sh ]] || die "no peers' decks at $peers_src (the checkout sits beside shared/)"
    cp -r "$peers_src" "$p"
    chmod -R u+w "$p"  # the shared copy is read-only; run_all.sh writes next to itself
  fi
  env=(NSETTLE="$w_nsettle")
  [[ $n == 100000 ]] && env+=(NREST=4000)  # the peers' README: 100k discharge is 2000 + 4000 steps
  if [[ ! -s $p/common/init_$n.data ]]; then
    timed_stage "peers init N=$n" "$work/logs/prepare_peers_init_$n.log" \
      env -C "$p" "${env[@]}" ./run_all.sh "$n" init
    redo=1
  fi
  if ((redo)) || [[ ! -s $p/lammps/settled_$n.restart || ! -s $p/liggghts/settled_$n.restart ]]; then
    timed_stage "peers settle N=$n (LAMMPS and LIGGGHTS side by side, $w_nsettle steps)" \
      "$work/logs/prepare_peers_settle_$n.log" env -C "$p" "${env[@]}" ./run_all.sh "$n" settle
    redo=1
  fi
  if ((redo)) || [[ ! -s $p/lammps/window_$n.restart || ! -s $p/liggghts/window_$n.restart ]]; then
    timed_stage "peers discharge N=$n (LAMMPS and LIGGGHTS side by side)" \
      "$work/logs/prepare_peers_discharge_$n.log" env -C "$p" "${env[@]}" ./run_all.sh "$n" discharge
  fi
  for code in lammps liggghts; do
    [[ -s $p/$code/window_$n.restart ]] || die "$p/$code/window_$n.restart missing after the discharge stage"
    grep -q "Loop time of .* with $n atoms" "$p/logs/${code}_discharge_$n.log" ||
      die "$p/logs/${code}_discharge_$n.log: no completed run with $n atoms"
  done
}

prepare_grainflow() {
  local n=$1 out h5 t
  out=$work/prepare/grainflow_$n h5=$work/grainflow_${n}_window.h5
  window_info "$n"
  [[ -s $h5 ]] && return
  rm -rf "$out"
  mkdir -p "$out"
  timed_stage "grainflow N=$n to t = $w_start s (2 ranks)" "$work/logs/prepare_grainflow_$n.log" \
    mpirun -np 2 "$grainflow" run "$work/cases/prepare_$n.toml" -o "$out"
  [[ -s $out/checkpoint.h5 ]] || die "$out/checkpoint.h5 not written"
  t=$(field "$out/summary.json" simulated_time_s)
  awk -v t="$t" -v s="$w_start" -v dt="$w_dt" 'BEGIN { exit !(t - s < dt / 2 && s - t < dt / 2) }' ||
    die "$out: the run ended at t = $t s, not at the window start $w_start s"
  mv "$out/checkpoint.h5" "$h5"
}

# --- time ---------------------------------------------------------------------------------------
field() { sed -n "s/.*\"$2\": \([0-9.eE+-]*\).*/\1/p" "$1"; }

variant_case() {  # variant_case N VARIANT -> prints the case path, checked by grainflow check
  local n=$1 v=$2 np mode axis repro f
  [[ $v =~ ^np([0-9]+)-(default|(static|dynamic)-([xyz])(-repro)?)$ ]] ||
    die "bad variant '$v' in GRAINFLOW_VARIANTS (npR-MODE-AXIS[-repro] or npR-default)"
  np=${BASH_REMATCH[1]} mode=${BASH_REMATCH[3]} axis=${BASH_REMATCH[4]} repro=${BASH_REMATCH[5]}
  f=$work/cases/window_${n}_${v#np*-}.toml
  cp "$work/cases/window_$n.toml" "$f"
  if [[ -n $mode ]]; then
    toml_set "$f" decomposition grid ""
    toml_set "$f" decomposition mode "\"$mode\""
    toml_set "$f" decomposition axis "\"$axis\""
    toml_set "$f" decomposition reproducible "$([[ -n $repro ]] && echo true || echo false)"
    [[ $(toml_get "$f" decomposition mode) == "$mode" && $(toml_get "$f" decomposition axis) == "$axis" ]] ||
      die "$f: could not set the decomposition"
  fi
  "$grainflow" check "$f" -n "$np" >"$f.check" 2>&1 ||
    die "grainflow check refused variant $v ($f): $(cat "$f.check")"
  echo "$f"
}

run_checked() {  # run_checked WHAT LOG COMMAND...
  local what=$1 log=$2 rc=0
  shift 2
  "$@" >"$log" 2>&1 || rc=$?
  ((rc == 0)) || { tail -n 20 "$log" >&2; die "$what failed (exit $rc); see $log"; }
}

loop_rate() {  # N x steps / loop time from a LAMMPS/LIGGGHTS log
  sed -n 's/^Loop time of \([0-9.eE+-]*\) on [0-9]* procs for \([0-9]*\) steps with \([0-9]*\) atoms.*/\1 \2 \3/p' "$1" |
    tail -1 | awk '{ if ($1 > 0) printf "%.6g", $2 * $3 / $1 }'
}

time_size() {
  local n=$1 series rec v np f out r pps rate mass log mpi="mpirun --bind-to core -np"
  window_info "$n"
  local h5=$work/grainflow_${n}_window.h5 p=$work/peers
  [[ -s $h5 ]] || die "$h5 missing: run the prepare stage first"
  for code in lammps liggghts; do
    [[ -s $p/$code/window_$n.restart ]] || die "$p/$code/window_$n.restart missing: run the prepare stage first"
  done
  series=$work/series/$(date -u +%Y%m%dT%H%M%SZ)_N$n
  mkdir -p "$series"
  rec=$series/runs.tsv
  printf 'code\tconfig\tnp\trep\tpps\trate\tmass_end\n' >"$rec"
  declare -A vcase
  for v in $variants; do vcase[$v]=$(variant_case "$n" "$v"); done
  echo "$(stamp) time: N = $n, $w_nwin steps (t = $w_start-$w_end s), $reps repetition(s), in $series"
  for r in $(seq 1 "$reps"); do  # repetitions outermost
    for v in $variants; do
      np=${v%%-*}; np=${np#np}; out=$series/grainflow_${v}_r$r
      run_checked "grainflow $v (N=$n, rep $r)" "$out.log" \
        $mpi "$np" "$grainflow" run "${vcase[$v]}" -o "$out" --restart "$h5"
      [[ -s $out/summary.json ]] || die "$out/summary.json not written"
      pps=$(field "$out/summary.json" particle_steps_per_second)
      rate=$(field "$out/summary.json" discharge_rate_kg_per_s)
      mass=$(tail -n 1 "$out/discharge.csv" | cut -d, -f5)
      [[ $(field "$out/summary.json" steps) == $(field "$out/summary.json" start_step) ]] &&
        die "$out: no steps were run"
      { echo "== grainflow $v rep $r"; grep -E '^(done|discharge|filling|memory):' "$out.log" || tail -n 2 "$out.log"; } >>"$series/closing_lines.txt"
      printf 'grainflow\t%s\t%s\t%s\t%s\t%s\t%s\n' "${v#np*-}" "$np" "$r" "$pps" "${rate:--}" "${mass:--}" >>"$rec"
      echo "$(stamp) rep $r grainflow $v: $pps particle-steps/s, discharge rate ${rate:--} kg/s, mass below at the end ${mass:--} kg"
    done
    for cfg in "liggghts 1 static" "liggghts 2 static-z" "liggghts 2 static-x" "lammps 1 static" "lammps 2 rcb"; do
      read -r code np mode <<<"$cfg"
      log=$series/win_${code}_N${n}_np${np}_${mode}_r$r.log
      case $code-$np-$mode in  # run_all.sh's windows stage, one command line each
        liggghts-1-static) run_checked "$cfg" "$log.out" env -C "$p/liggghts" $mpi 1 liggghts -in in.window -var N "$n" -var nwin "$w_nwin" -log "$log" -screen /dev/null ;;
        liggghts-2-static-z) run_checked "$cfg" "$log.out" env -C "$p/liggghts" $mpi 2 liggghts -in in.window -var N "$n" -var nwin "$w_nwin" -var px 1 -var py 1 -var pz 2 -log "$log" -screen /dev/null ;;
        liggghts-2-static-x) run_checked "$cfg" "$log.out" env -C "$p/liggghts" $mpi 2 liggghts -in in.window -var N "$n" -var nwin "$w_nwin" -var px 2 -var py 1 -var pz 1 -log "$log" -screen /dev/null ;;
        lammps-1-static) run_checked "$cfg" "$log.out" env -C "$p/lammps" $mpi 1 lmp -in in.window -var N "$n" -var nwin "$w_nwin" -var bal none -log "$log" -screen none ;;
        lammps-2-rcb) run_checked "$cfg" "$log.out" env -C "$p/lammps" $mpi 2 lmp -in in.window -var N "$n" -var nwin "$w_nwin" -var bal rcb -log "$log" -screen none ;;
      esac
      pps=$(loop_rate "$log")
      [[ -n $pps ]] || die "$log: no 'Loop time ... with $n atoms' line"
      grep -q "for $w_nwin steps with $n atoms" "$log" || die "$log: not $w_nwin steps with $n atoms"
      printf '%s\t%s\t%s\t%s\t%s\t-\t-\n' "$code" "$mode" "$np" "$r" "$pps" >>"$rec"
      echo "$(stamp) rep $r $code np$np $mode: $pps particle-steps/s"
    done
  done
  table "$n" "$rec" | tee "$work/peers_window_$n.md"
  cp "$work/peers_window_$n.md" "$series/"
  echo "closing lines of the grainflow runs: $series/closing_lines.txt"
}

table() {  # table N RUNS.TSV: the markdown table of one size
  local describe dirty
  describe=$(git -C "$repo" describe --always --tags 2>/dev/null || echo unknown)
  dirty=$(git -C "$repo" --no-optional-locks status --porcelain --untracked-files=no 2>/dev/null | head -c1)
  [[ -n $dirty ]] && describe+="-dirty"
  N=$1 NWIN=$w_nwin START=$w_start END=$w_end REPS=$reps HOST=$(uname -n) DESCRIBE=$describe \
    BUILD=$build BUILT=$(date -u -r "$grainflow" '+%Y-%m-%d %H:%M UTC') LABEL=${LABEL:-} WHEN=$(date -u '+%Y-%m-%d %H:%M UTC') python3 - "$2" <<'EOF'
import csv, os, statistics, sys
e = os.environ
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
runs = {}
for r in rows:
    runs.setdefault((r["code"], r["config"], int(r["np"])), []).append(r)
def med(key):
    v = runs.get(key)
    return statistics.median(float(x["pps"]) for x in v) if v else None
def ratio(a, b):
    return "%.2f" % (a / b) if a and b else "–"
lig1, lig2x = med(("liggghts", "static", 1)), med(("liggghts", "static-x", 2))
lig2z = med(("liggghts", "static-z", 2))
gf1 = {c: med(("grainflow", c, 1)) for (code, c, np) in runs if code == "grainflow" and np == 1}
def base1(code, config):  # the 1-rank run a 2-rank run's efficiency is measured against
    if code != "grainflow": return med((code, "static", 1))
    if config in gf1: return gf1[config]
    if config.endswith("-repro"): return gf1.get("dynamic-z-repro")
    return gf1.get("dynamic-z", gf1.get("default"))
print("### Reference hopper, N = %s: %s-step window, t = %s–%s s (from 0.06 s after the orifice opens)"
      % (e["N"], e["NWIN"], e["START"], e["END"]))
print()
print("%s on `%s`; repository at `%s` (git describe when timed); binary %s/insitu/grainflow built"
      " %s; median of %s repetition(s), interleaved.%s"
      % (e["WHEN"], e["HOST"], e["DESCRIBE"], e["BUILD"], e["BUILT"], e["REPS"],
         " **%s.**" % e["LABEL"] if e["LABEL"] else ""))
print()
print("| code | ranks | configuration | median M particle-steps/s | min – max | / LIGGGHTS | 2-rank efficiency | reproducible / default | discharge rate kg/s (median) |")
print("|---|---|---|---|---|---|---|---|---|")
for (code, config, np), v in runs.items():
    ps = [float(x["pps"]) for x in v]
    m = statistics.median(ps)
    vs = ratio(m, lig1) + " (np1)" if np == 1 else ratio(m, lig2x) + " (np2 x)" if np == 2 else "–"
    if code != "grainflow": vs = "–"
    eff = "%.0f %%" % (100 * m / (np * base1(code, config))) if np > 1 and base1(code, config) else "–"
    rep = "–"
    if code == "grainflow" and config.endswith("-repro"):
        rep = ratio(m, med(("grainflow", config[:-len("-repro")], np)))
    rates = [float(x["rate"]) for x in v if x["rate"] not in ("-", "")]
    rate = "%.4g" % statistics.median(rates) if rates else "–"
    print("| %s | %d | %s | %.2f | %.2f – %.2f | %s | %s | %s | %s |"
          % (code, np, config, m / 1e6, min(ps) / 1e6, max(ps) / 1e6, vs, eff, rep, rate))
print()
if lig2x and lig2z:
    print("LIGGGHTS' faster 2-rank cut in this series: %s (x %.2f M, z %.2f M); grainflow's 2-rank"
          " ratios are against static x." % ("x" if lig2x >= lig2z else "z", lig2x / 1e6, lig2z / 1e6))
print("Throughput: grainflow's `particle_steps_per_second` (summary.json: particles × steps / wall"
      " time of the stepping loop, restart read excluded); LIGGGHTS and LAMMPS: N × steps / \"Loop"
      " time\". Command: `tests/benchmarks/peers_window.sh BUILD %s \"%s\"`." % (e["REPS"], e["N"]))
print()
print("| run | rep | M particle-steps/s | discharge rate kg/s | mass below the orifice at the end, kg |")
print("|---|---|---|---|---|")
for r in rows:
    print("| %s np%s %s | %s | %.3f | %s | %s |" % (r["code"], r["np"], r["config"], r["rep"],
          float(r["pps"]) / 1e6, r["rate"], r["mass_end"]))
EOF
}

{ main "$@"; exit; }  # one compound command: bash has read it all before running it
