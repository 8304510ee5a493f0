"""The scaling model (docs/figures/speedup.py, scaling_model.py) end to end on a small discharge.

Usage: check_scaling_model.py GRAINFLOW "MPIEXEC ..." CASE SPEEDUP_PY WINDOW_CASE_PY FIXTURE WORK

Runs CASE (a small hopper with [filling]) on 2 ranks with checkpoints, restarts a short window
from a checkpoint after the opening on 3, 1 and 2 ranks with static planes, and runs speedup.py
on them.
Fails unless the figures and scaling_model.json are written, the model's particles and ghosts
per rank at the window's start agree with what the run itself counted, every projected
speed-up is 1 on one rank and never above the rank count, the measured 2-rank speed-up is set
against the model's, and a run without the model's
diagnostics columns (FIXTURE/static) is refused by name.
"""
import glob
import json
import os
import re
import shutil
import subprocess
import sys

import h5py


def run(command, what):
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"{what} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
    return result.stdout


def main(argv):
    grainflow, mpiexec, case, speedup, window_case, fixture, work = argv[1:8]
    mpiexec = mpiexec.split()
    python = sys.executable
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    with open(case) as f:
        text = f.read()
    text, n = re.subn(r"(?m)^(diagnostics_interval = [^\n]*)",
                      r"\1\ncheckpoint_interval = 0.03\ncheckpoint_keep = 100", text)
    if n != 1:
        sys.exit(f"{case}: no diagnostics_interval line to add checkpoints after")
    fill_case = os.path.join(work, "fill.toml")
    with open(fill_case, "w") as f:
        f.write(text)
    full = os.path.join(work, "run")
    run(mpiexec + ["-n", "2", grainflow, "run", fill_case, "-o", full], "the 2-rank run")
    with open(os.path.join(full, "summary.json")) as f:
        opened = json.load(f)["gate_open_time_s"]

    after = []
    for path in glob.glob(os.path.join(full, "checkpoint-*.h5")):
        with h5py.File(path, "r") as f:
            t = float(f.attrs["time_s"])
        if opened + 0.02 <= t <= opened + 0.08:
            after.append((t, path))
    if not after:
        sys.exit(f"{full}: no checkpoint 0.02-0.08 s after the opening at {opened} s")
    checkpoint = min(after)[1]
    window_toml = os.path.join(work, "window.toml")
    run([python, window_case, case, checkpoint, "static", "0.006", window_toml], "window_case.py")
    window = os.path.join(work, "window")
    run(mpiexec + ["-n", "3", grainflow, "run", window_toml, "-o", window, "--restart", checkpoint],
        "the 3-rank window")

    serial_parallel = []
    for ranks in (1, 2):
        d = os.path.join(work, f"window_np{ranks}")
        run(mpiexec + ["-n", str(ranks), grainflow, "run", window_toml, "-o", d, "--restart",
                       checkpoint], f"the {ranks}-rank window")
        serial_parallel += ["--measured", "tiny", str(ranks), d]
    figures = os.path.join(work, "figures")
    out = run([python, speedup, "--case", "tiny", full, "4", "--fit", full, window,
               "--check", window, "--check-discharge", "tiny", "dynamic", full,
               "--grids", "tiny", "1x1x4,2x2x1", "--out", figures]
              + serial_parallel, "speedup.py")
    failures = []
    for name in ("speedup.png", "topology.png", "scaling_model.json"):
        if not os.path.isfile(os.path.join(figures, name)):
            failures.append(f"{name} was not written")
    with open(os.path.join(figures, "scaling_model.json")) as f:
        report = json.load(f)
    check = report["checks"][0]
    for model, measured in zip(check["particles"]["model"], check["particles"]["measured"]):
        if abs(model - measured) > 0.02 * measured + 3:
            failures.append(f"particles per rank: model {check['particles']['model']}, "
                            f"measured {check['particles']['measured']}")
            break
    ghosts_model, ghosts_measured = sum(check["ghosts"]["model"]), sum(check["ghosts"]["measured"])
    if ghosts_measured <= 0 or abs(ghosts_model - ghosts_measured) > 0.2 * ghosts_measured + 5:
        failures.append(f"ghosts: model {check['ghosts']['model']}, "
                        f"measured {check['ghosts']['measured']}")
    over_discharge = [c["imbalance_over_discharge"] for c in report["checks"]
                      if "imbalance_over_discharge" in c]
    if len(over_discharge) != 1 or not all(v >= 1 for v in over_discharge[0].values()):
        failures.append(f"no imbalance over the discharge, or one below 1: {over_discharge}")
    two_ranks = [v for k, v in report["cases"]["tiny"]["speedup"].items()
                 if k.startswith("2 ranks at")]
    if len(two_ranks) != 1 or not all(x > 0 for x in two_ranks[0]):
        failures.append(f"no measured and projected 2-rank speed-up: {two_ranks}")
    for label, values in report["cases"]["tiny"]["speedup"].items():
        if not isinstance(values, dict):
            continue
        for ranks, value in values.items():
            if int(ranks) == 1 and abs(value - 1) > 1e-9:
                failures.append(f"{label}: speed-up {value} on one rank")
            if value > int(ranks) * (1 + 1e-9) or value <= 0:
                failures.append(f"{label}: speed-up {value} on {ranks} ranks")

    refused = subprocess.run([python, speedup, "--case", "tiny", full, "4", "--fit",
                              os.path.join(fixture, "static"), "--out", figures],
                             capture_output=True, text=True)
    if refused.returncode == 0 or "no ghosts_0 column" not in refused.stderr:
        failures.append("a run without the ghosts columns was not refused by name: " +
                        refused.stderr.strip())
    if failures:
        print(out)
        sys.exit("\n".join(failures))
    print(out)
    print("scaling model: figures written, counts agree, speed-ups within [0, ranks]")


if __name__ == "__main__":
    main(sys.argv)
