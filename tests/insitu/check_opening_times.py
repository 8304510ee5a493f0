"""Checks that a run with insitu.times_after_opening wrote its images at those times.

Usage: check_opening_times.py RUN_DIR PIPELINE TIME_STEP_S STEPS_PER_CALL T1 [T2 ...]

The images of RUN_DIR/images/PIPELINE must be named by exactly these steps: 0, every
STEPS_PER_CALL after it, the first step at or after the gate's opening (summary.json) plus each Ti,
and the last step. Exits 1 with the difference when they are not.
"""
import json
import math
import os
import re
import sys


def main(argv):
    run, pipeline, dt, every = argv[1], argv[2], float(argv[3]), int(argv[4])
    after = [float(t) for t in argv[5:]]
    with open(os.path.join(run, "summary.json")) as f:
        summary = json.load(f)
    steps, opened = summary["steps"], summary["gate_open_time_s"]
    wanted = {0, steps} | set(range(every, steps + 1, every))
    for t in after:
        wanted.add(math.ceil((opened + t) / dt - 1e-6))
    folder = os.path.join(run, "images", pipeline)
    found = set()
    for name in os.listdir(folder):
        m = re.fullmatch(re.escape(pipeline) + r"_(\d+)\.png", name)
        if m:
            found.add(int(m.group(1)))
    if found != wanted:
        print(f"{folder}: expected images at steps {sorted(wanted)}, found {sorted(found)}"
              f" (gate opened at t = {opened} s)")
        return 1
    print(f"{folder}: images at steps {sorted(found)}, the opening at t = {opened} s plus {after}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
