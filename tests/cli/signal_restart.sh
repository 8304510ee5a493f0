#!/usr/bin/env bash
# A run signalled mid-run stops with a checkpoint, summary.json marked interrupted and the
# exit code of its signal; restarted from the checkpoint it ends bit-identical (reproducible
# mode) to the uninterrupted run. Usage: signal_restart.sh GRAINFLOW MPIEXEC CASE OUT SIGNAL
#   SIGNAL: TERM (to one rank: exit 143 on every rank), USR1 (to mpirun, which forwards it to
#   every rank: exit 0), MPIRUN_TERM (SIGTERM to mpirun itself, run with a raised
#   odls_base_sigkill_timeout as docs/checkpoint.md says), or WALL (--max-wall-time, no
#   signal: exit 0).
set -u
grainflow=$1 digest=$2 mpiexec=$3 case_file=$4 out=$5 sig=$6
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf "$out" && mkdir -p "$out"
# Open MPI 4 passes a SIGTERM on to the ranks only odls_base_sigkill_timeout seconds after it
# got it, and kills them as long again later; the default, 1 s, may be too short to write the
# checkpoint on a busy machine (docs/checkpoint.md).
kill_timeout_s=2
mpi_options=()
[[ $sig == MPIRUN_TERM ]] && mpi_options=(--mca odls_base_sigkill_timeout $kill_timeout_s)
mpi() { "$mpiexec" --oversubscribe "${mpi_options[@]}" -np 2 "$@"; }
if [[ $sig == WALL || $sig == MPIRUN_TERM ]]; then
  # Longer, so that the limit (ten times: 62 500 steps) or mpirun's delayed SIGTERM falls
  # mid-run however fast the machine: the SIGTERM reaches the ranks kill_timeout_s after the
  # run is under way, and 0.15 s (18 750 steps) took about 2.2 s on 2 ranks here, which once
  # ended first: 0.4 s (50 000 steps) leaves the run seconds to go.
  end=0.5
  [[ $sig == MPIRUN_TERM ]] && end=0.4
  sed "s/^end = 0.05$/end = $end/" "$case_file" > "$out/long.toml"
  grep -q "^end = $end$" "$out/long.toml" || fail "$case_file: no 'end = 0.05' line to lengthen"
  case_file=$out/long.toml
fi

# The uninterrupted run, its final checkpoint the reference.
mpi "$grainflow" run "$case_file" -o "$out/whole" > "$out/whole.log" 2>&1 || fail "uninterrupted run: $(cat "$out/whole.log")"
mpi "$grainflow" run "$case_file" -o "$out/whole" --restart "$out/whole/checkpoint.h5" \
  > /dev/null 2>&1 && fail "a restart at the end must be refused"

# The interrupted run.
extra=()
[[ $sig == WALL ]] && extra=(--max-wall-time 3s)
mpi "$grainflow" run "$case_file" -o "$out/part" "${extra[@]}" > "$out/part.log" 2>&1 &
launcher=$!
if [[ $sig != WALL ]]; then
  # Signal once the run is under way: diagnostics.csv has rows beyond its first samples.
  for _ in $(seq 600); do
    rows=0
    [[ -f $out/part/diagnostics.csv ]] && rows=$(wc -l < "$out/part/diagnostics.csv")
    (( rows > 5 )) && break
    sleep 0.05
  done
  (( rows > 5 )) || fail "the run did not start: $(cat "$out/part.log")"
  # The launcher is mpirun itself, or a subshell whose child it is.
  mpirun_pid=$launcher
  case $(ps -o comm= -p "$launcher") in
    mpirun | mpiexec | orterun) ;;
    *) mpirun_pid=$(pgrep -P "$launcher" -o) || fail "no mpirun under $launcher" ;;
  esac
  if [[ $sig == TERM ]]; then
    rank=$(pgrep -P "$mpirun_pid" -n grainflow) || fail "no rank process under mpirun $mpirun_pid"
    kill -TERM "$rank"
  elif [[ $sig == MPIRUN_TERM ]]; then
    kill -TERM "$mpirun_pid"
  else
    kill -USR1 "$mpirun_pid"
  fi
fi
wait "$launcher"
code=$?
expected=0
[[ $sig == TERM ]] && expected=143
# mpirun's own code after it was sent SIGTERM: 1, whatever the ranks returned.
[[ $sig == MPIRUN_TERM ]] && expected=1
cat "$out/part.log"
(( code == expected )) || fail "exit code $code after $sig, expected $expected"
grep -q '"interrupted": true' "$out/part/summary.json" || fail "summary.json not marked interrupted"
checkpoint=$(sed -n 's/.*"checkpoint": "\(.*\)".*/\1/p' "$out/part/summary.json")
[[ -f $checkpoint ]] || fail "summary.json names no checkpoint that exists: '$checkpoint'"
n=$(grep -c "grainflow: stopped by" "$out/part.log")
(( n == 1 )) || fail "the stop line printed $n times"
grep -q -- "--restart $checkpoint" "$out/part.log" || fail "no --restart command in the stop line"
steps=$(sed -n 's/.*"steps": \([0-9]*\).*/\1/p' "$out/part/summary.json")
total=$(sed -n 's/.*"steps": \([0-9]*\).*/\1/p' "$out/whole/summary.json")
(( steps > 0 && steps < total )) || fail "stopped at step $steps, expected within (0, $total)"

# The restart, from the directory (its newest readable checkpoint).
mpi "$grainflow" run "$case_file" -o "$out/rest" --restart "$out/part" > "$out/rest.log" 2>&1 \
  || fail "restart: $(cat "$out/rest.log")"
# The final checkpoints: the same step, every particle's state the same bit for bit.
whole=$("$digest" "$out/whole/checkpoint.h5") || fail "digest: $whole"
rest=$("$digest" "$out/rest/checkpoint.h5") || fail "digest: $rest"
[[ $whole == "$rest" ]] || fail "the restarted run ends at '$rest', the uninterrupted one at '$whole'"
echo "stopped at step $steps of $total by $sig; restart bit-identical"
