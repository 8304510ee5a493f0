#!/usr/bin/python3
"""docs/figures/make_figures.py on two real runs' output (tests/data/figure_runs: the 20k
window on 2 ranks, dynamic z and static x planes): every figure is written, and each
per-rank figure shows a line for each rank (matplotlib's first two colours).

Usage: check_make_figures.py MAKE_FIGURES RUNS_DIR
"""
import os
import subprocess
import sys
import tempfile

import matplotlib.image as mpimg
import numpy as np

FIGURES = ["compute_per_rank", "particles_per_rank", "contacts_per_rank", "planes", "discharge"]
RANK_COLOURS = [(0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E)]  # tab:blue, tab:orange
LINE_COLOURS = RANK_COLOURS + [(0x2C, 0xA0, 0x2C), (0xD6, 0x27, 0x28)]  # and tab:green, tab:red


def pixels_of(image, colour, tolerance=12):
    rgb = (image[:, :, :3] * 255).astype(int)
    return int((np.abs(rgb - np.array(colour)).max(axis=2) <= tolerance).sum())


def main(make_figures, runs):
    failures = []
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([sys.executable, make_figures, os.path.join(runs, "dynamic"),
                        "--static", os.path.join(runs, "static"), "--out", out], check=True)
        for name in FIGURES:
            path = os.path.join(out, name + ".png")
            if not os.path.isfile(path):
                failures.append(f"{name}.png not written")
                continue
            image = mpimg.imread(path)
            if name.endswith("_per_rank"):
                # Dynamic on the left: its ranks' loads differ, so both lines show. Static on
                # the right: its two slabs may hold the same count, one line over the other.
                half = image.shape[1] // 2
                for rank, colour in enumerate(RANK_COLOURS):
                    if pixels_of(image[:, :half], colour) < 50:
                        failures.append(f"{name}.png: no line for rank {rank} (dynamic)")
                if max(pixels_of(image[:, half:], c) for c in RANK_COLOURS) < 50:
                    failures.append(f"{name}.png: no line in the static panel")
            elif max(pixels_of(image, c) for c in LINE_COLOURS) < 50:
                failures.append(f"{name}.png: nothing drawn")
        # A directory that is not a run is refused with its name, not a traceback.
        bad = subprocess.run([sys.executable, make_figures, out, "--out", out],
                             capture_output=True, text=True)
        if bad.returncode == 0 or "diagnostics.csv: missing" not in bad.stderr:
            failures.append("a directory without diagnostics.csv was not refused by name: " +
                            bad.stderr.strip())
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
