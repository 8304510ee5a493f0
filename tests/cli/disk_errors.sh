#!/usr/bin/env bash
# Failed writes stop a 2-rank run on every rank with exit code 1 and one message naming the
# file, and never crash or hang: diagnostics.csv and summary.json on a full device (/dev/full),
# summary.json that cannot be opened, and a checkpoint on a full file system (a small tmpfs, skipped with a reason where the test
# cannot mount one). Usage: disk_errors.sh GRAINFLOW MPIEXEC CASE OUT
set -u
grainflow=$1 mpiexec=$2 case_file=$3 out=$4
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf "$out" && mkdir -p "$out"
run() {  # run NAME OUTDIR [args]: sets code and log
  local name=$1 dir=$2
  shift 2
  timeout 240 "$mpiexec" --oversubscribe -np 2 "$grainflow" run "$case_file" -o "$dir" "$@" \
    > "$out/$name.log" 2>&1
  code=$?
  log=$(cat "$out/$name.log")
}
# shellcheck source=../support/failed_write_checks.sh
source "$(dirname "$0")/../support/failed_write_checks.sh"
expect_failure() {  # expect_failure NAME FILE: exit 1, one message naming FILE
  check_failed_write "$1" "$2" "$code" "$out/$1.log"
}

[[ -w /dev/full ]] || { echo "SKIP: no /dev/full"; exit 77; }
# diagnostics.csv on a full device: the first row that cannot be written stops the run.
mkdir -p "$out/csv" && ln -s /dev/full "$out/csv/diagnostics.csv"
run csv "$out/csv"
expect_failure csv diagnostics.csv
# summary.json on a full device: not an empty summary behind "done".
mkdir -p "$out/summary" && ln -s /dev/full "$out/summary/summary.json"
run summary "$out/summary"
expect_failure summary summary.json
# summary.json that cannot be opened (a directory in its place): the open's own reason.
mkdir -p "$out/summary_dir/summary.json"
run summary_dir "$out/summary_dir"
expect_failure summary_dir summary.json
grep -q "summary.json: Is a directory" "$out/summary_dir.log" ||
  fail "summary_dir: the message does not give the open's reason: $(grep -m1 cannot "$out/summary_dir.log")"

# A checkpoint on a full file system.
mnt="$out/full"
mkdir -p "$mnt"
if ! mount -t tmpfs -o size=256k tmpfs "$mnt" 2> "$out/mount.log"; then
  echo "SKIP: the full-disk checkpoint case needs a small tmpfs, and mount refused: $(cat "$out/mount.log")"
  exit 77
fi
trap 'umount "$mnt"' EXIT
run checkpoint "$mnt/run" --max-wall-time 1h
expect_failure checkpoint checkpoint.h5
ls "$mnt/run"/*.tmp > /dev/null 2>&1 && fail "checkpoint: a temporary file was left behind"
echo "all failed writes reported"
