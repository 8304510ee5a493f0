#!/usr/bin/env bash
# In-situ output that cannot be written stops a 2-rank run on every rank with exit 1 and one
# message naming the file, never a hang and never "done": a read-only file system and a full one
# (small tmpfs) mounted where the built-in pipelines write (OUT/images, OUT/extracts), where a
# script writes when Catalyst finalises it, and under insitu.json and an MP4 movie (through a
# link into the tmpfs). Skipped (exit 77) where the test cannot mount a tmpfs; the movie cases
# where ffmpeg is not on PATH.
# Usage: write_errors.sh GRAINFLOW MPIEXEC XVFB_RUN BASE_CASE OUT  (XVFB_RUN may be "")
set -u
grainflow=$1 mpiexec=$2 xvfb_run=$3 base_case=$4 out=$5
here=$(cd "$(dirname "$0")" && pwd)
fail() { echo "FAIL: $*" >&2; exit 1; }
# shellcheck source=../support/failed_write_checks.sh
source "$(dirname "$0")/../support/failed_write_checks.sh"
unmount_all() {  # every tmpfs this test mounted under OUT, also those of an interrupted run
  local m
  for m in $(awk -v p="$out/" 'index($2, p) == 1 {print $2}' /proc/mounts | sort -r); do
    umount "$m"
  done
}
unmount_all
trap unmount_all EXIT
rm -rf "$out" && mkdir -p "$out"

# mount_tmpfs DIR OPTIONS, or skip.
mount_tmpfs() {
  mkdir -p "$1"
  if ! mount -t tmpfs -o "$2" tmpfs "$1" 2> "$out/mount.log"; then
    echo "SKIP: the test needs to mount a small tmpfs, and mount refused: $(cat "$out/mount.log")"
    exit 77
  fi
}

# case_with PIPELINES: the base case with an [insitu] table of its own (the base's is its last).
case_with() {
  sed '/^\[insitu\]/,$d' "$base_case"
  printf '[insitu]\npipelines = [%s]\ninterval_steps = 1000\nimage_size = [320, 240]\n' "$1"
}

launcher=()
[[ -n $xvfb_run ]] && launcher=("$xvfb_run" -a -s "-screen 0 1280x1024x24 -noreset")
# expect_failure NAME PIPELINES WHERE OPTIONS FILE [LINK]: with a tmpfs mounted at OUT/NAME/WHERE
# (mount OPTIONS; "full" fills it first, "nearly_full" all but one page of it), the run exits 1
# with one message naming FILE. With
# LINK, OUT/NAME/LINK is first made a link to a file of that name in the tmpfs: for a file that
# is written next to others (insitu.json, a movie).
expect_failure() {
  local name=$1 pipelines=$2 where=$3 options=$4 file=$5 link=${6:-}
  local run=$out/$name
  case_with "$pipelines" > "$out/$name.toml"
  if [[ $options == full || $options == nearly_full ]]; then
    mount_tmpfs "$run/$where" size=64k
    local count=()
    [[ $options == nearly_full ]] && count=(count=15)
    dd if=/dev/zero of="$run/$where/filler" bs=4k "${count[@]}" 2> /dev/null  # until it is full
  else
    mount_tmpfs "$run/$where" "$options"
  fi
  if [[ -n $link ]]; then
    mkdir -p "$(dirname "$run/$link")"
    ln -s "$run/$where/$(basename "$link")" "$run/$link"
  fi
  timeout 300 "${launcher[@]}" "$mpiexec" --oversubscribe -np 2 "$grainflow" run \
    "$out/$name.toml" -o "$run" > "$out/$name.log" 2>&1
  check_failed_write "$name" "$file" $? "$out/$name.log"
}

# Read-only: ParaView cannot make the pipeline's directory (it only printed so, and went on).
expect_failure images_read_only '"layers"' images ro,size=64k images/layers/layers_000000.png
expect_failure extracts_read_only '"extracts"' extracts ro,size=64k \
  extracts/particles/particles_000000.pvtp
# Full: the PNG writer says only "Ran out of disk space", the XML writers leave empty files.
expect_failure images_full '"layers"' images full images/layers/layers_000000.png
expect_failure extracts_full '"extracts"' extracts full extracts/particles/particles_000000
# A script's extract written when Catalyst finalises the pipeline (VTK's XML writer only prints
# that it cannot open the file).
expect_failure finalize_read_only "\"$here/finalize_writer.py\"" final ro,size=64k \
  final/particles_0.vtp
# insitu.json, written last.
expect_failure insitu_json_full '"layers"' json_disk full insitu.json insitu.json
# Movies: ffmpeg, on rank 0, cannot write them. A disk that fills while ffmpeg writes (the movie
# is about 15 KiB, one page is free) fails only its trailer, after which ffmpeg exits 0 unless
# told not to.
if command -v ffmpeg > /dev/null; then
  expect_failure movie_read_only '"layers"' movie_disk ro,size=64k images/layers/layers.mp4 \
    images/layers/layers.mp4
  expect_failure movie_disk_fills '"layers"' movie_disk nearly_full images/layers/layers.mp4 \
    images/layers/layers.mp4
else
  echo "SKIP (movie cases only): ffmpeg is not on PATH"
fi
echo "all failed in-situ writes reported"
