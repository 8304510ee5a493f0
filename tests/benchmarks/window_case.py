#!/usr/bin/python3
"""Writes a short window of a discharge case, to restart from one of its checkpoints.

Usage: tests/benchmarks/window_case.py CASE CHECKPOINT MODE WINDOW_S OUT [--rows-every S]
                                      [--grid PX,PY,PZ]

OUT is CASE without its [insitu] table, with decomposition.mode = MODE ("static" or "dynamic";
a restart splits the planes afresh, with equal particle counts), its discharge ending WINDOW_S
after CHECKPOINT's time, diagnostics every S (default WINDOW_S / 4), no checkpoints and, with
--grid, decomposition.grid = [PX, PY, PZ] in place of its axis. Run it
with `grainflow run OUT --restart CHECKPOINT`: the scaling model (docs/figures/speedup.py
--check, --fit) reads such windows' diagnostics.
"""
import argparse
import re
import sys

import h5py


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("case", "checkpoint", "mode", "window_s", "out"):
        parser.add_argument(name)
    parser.add_argument("--rows-every", type=float)
    parser.add_argument("--grid", help="PX,PY,PZ: a grid of boxes instead of slabs")
    args = parser.parse_args(argv)
    window_s = float(args.window_s)
    with h5py.File(args.checkpoint, "r") as f:
        t, settled = float(f.attrs["time_s"]), float(f.attrs.get("settled_time_s", -1))
    if settled < 0:
        sys.exit(f"{args.checkpoint}: not from a case with [filling] (no settled_time_s)")
    with open(args.case) as f:
        text = f.read()
    if "\n[insitu]" in text:
        text = text[: text.index("\n[insitu]")] + "\n"

    def setting(key, value, required=True):
        nonlocal text
        text, n = re.subn(rf"(?m)^{key} = [^\n#]*", f"{key} = {value}", text)
        if required and n != 1:
            sys.exit(f"{args.case}: expected one '{key} = ...' line, found {n}")

    setting("discharge_time", f"{t - settled + window_s:.9g}")
    setting("progress_interval", f"{window_s:.9g}")
    setting("diagnostics_interval", f"{args.rows_every or window_s / 4:.9g}")
    text = re.sub(r"(?m)^checkpoint_(interval|keep) = [^\n]*\n", "", text)
    if re.search(r"(?m)^mode = ", text):
        setting("mode", f'"{args.mode}"')
    elif "\n[decomposition]\n" in text:
        text = text.replace("\n[decomposition]\n", f'\n[decomposition]\nmode = "{args.mode}"\n')
    else:
        text += f'\n[decomposition]\nmode = "{args.mode}"\n'
    if args.grid:
        grid = ", ".join(str(int(g)) for g in args.grid.split(","))
        text, n = re.subn(r'(?m)^axis = "[xyz]"[^\n]*', f"grid = [{grid}]", text)
        if n != 1:
            sys.exit(f"{args.case}: expected one 'axis = ...' line to replace with the grid")
    with open(args.out, "w") as f:
        f.write(text)


if __name__ == "__main__":
    main(sys.argv[1:])
