# Sourced by the failed-write tests (tests/cli/disk_errors.sh, tests/insitu/write_errors.sh):
# the checks every failed write must pass. Needs fail() from the caller.
# check_failed_write NAME FILE CODE LOG: the run did not hang, exited 1, printed one message
# naming FILE, and never said "done".
check_failed_write() {
  local name=$1 file=$2 code=$3 log=$4 text n
  text=$(cat "$log")
  (( code != 124 )) || fail "$name: the run hung"
  (( code == 1 )) || fail "$name: exit code $code, expected 1:"$'\n'"$text"
  n=$(grep -c "grainflow: run failed: .*$file" "$log")
  (( n == 1 )) || fail "$name: the message naming $file printed $n times:"$'\n'"$text"
  grep -q "^done:" "$log" && fail "$name: says done after a failed write"
  echo "$name: $(grep "grainflow: run failed" "$log")"
}
