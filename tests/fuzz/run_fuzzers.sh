#!/usr/bin/env bash
# Runs the libFuzzer targets for a fixed time each; not part of CI or ctest.
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
#         -DGRAINFLOW_INSITU=OFF -DGRAINFLOW_TESTS=OFF -DGRAINFLOW_FUZZ=ON
#   cmake --build build-fuzz --target case_reader_fuzz checkpoint_reader_fuzz checkpoint_edit_fuzz
#   tests/fuzz/run_fuzzers.sh build-fuzz 900 [case_reader|checkpoint_reader|checkpoint_edit]
# The seeds are the shipped cases and the test fixtures (case reader), and the checkpoint
# fixtures (checkpoint reader); the edit fuzzer's inputs are edits of the fixtures, from none. What the fuzzer adds goes to BUILD/fuzz/corpus/TARGET, kept
# between runs; crashing inputs to BUILD/fuzz/artifacts/TARGET. Prints each run's executions.
set -euo pipefail
build=${1:?usage: run_fuzzers.sh BUILD_DIR SECONDS [TARGET...]}
seconds=${2:?usage: run_fuzzers.sh BUILD_DIR SECONDS [TARGET...]}
shift 2
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(case_reader checkpoint_reader checkpoint_edit)
source_dir=$(cd "$(dirname "$0")/../.." && pwd)

seeds_of() {
  case $1 in
    case_reader) echo "$source_dir/cases $source_dir/tests/data/bad_cases $source_dir/tests/data/run_cases" ;;
    checkpoint_reader) echo "$source_dir/tests/data/checkpoints $source_dir/tests/fuzz/corpus/checkpoint_reader" ;;
    checkpoint_edit) echo "" ;;
    *) echo "unknown target $1 (case_reader, checkpoint_reader or checkpoint_edit)" >&2; exit 2 ;;
  esac
}
options_of() {
  case $1 in
    case_reader) echo "-dict=$source_dir/tests/fuzz/case_file.dict -max_len=65536" ;;
    checkpoint_reader) echo "-max_len=65536" ;;
    checkpoint_edit) echo "-max_len=4096" ;;
  esac
}
# HDF5 keeps free lists until exit and Open MPI leaks at exit by design: LeakSanitizer would
# report them as the checkpoint reader's.
leaks_of() {
  case $1 in
    case_reader) echo 1 ;;
    checkpoint_reader | checkpoint_edit) echo 0 ;;
  esac
}

status=0
for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/${t}_fuzz"
  [ -x "$exe" ] || { echo "$exe not built (GRAINFLOW_FUZZ=ON)" >&2; exit 2; }
  corpus="$build/fuzz/corpus/$t"
  artifacts="$build/fuzz/artifacts/$t/"
  mkdir -p "$corpus" "$artifacts"
  log="$build/fuzz/$t.log"
  # shellcheck disable=SC2046
  if ! ASAN_OPTIONS="detect_leaks=$(leaks_of "$t")" "$exe" -max_total_time="$seconds" -print_final_stats=1 -timeout=30 -rss_limit_mb=4096 \
      -artifact_prefix="$artifacts" $(options_of "$t") "$corpus" $(seeds_of "$t") >"$log" 2>&1; then
    status=1
    echo "$t: FINDING, see $log and $artifacts"
  fi
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  echo "$t: ${seconds} s, ${execs:-?} executions, corpus $(find "$corpus" -type f | wc -l) files," \
       "$(find "$artifacts" -type f | wc -l) artefacts"
done
exit $status
