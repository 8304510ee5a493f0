#!/usr/bin/env python3
"""Reduces a final.dump of in.test6 to CSV rows: model, angle, vt_ratio, cp_ratio, omega, vn."""
import math
import sys

from make_test6_spheres import ANGLES_DEG, DIAMETER, SPEED

model, dump = sys.argv[1], sys.argv[2]
with open(dump) as f:
    lines = f.read().splitlines()
header = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
names = lines[header].split()[2:]
for row in lines[header + 1:]:
    atom = dict(zip(names, map(float, row.split())))
    angle = ANGLES_DEG[int(atom["id"]) - 1]
    vx_in = SPEED * math.sin(math.radians(angle))
    vz_in = SPEED * math.cos(math.radians(angle))
    cp = atom["vx"] - DIAMETER / 2 * atom["omegay"]
    print(f"{model},{angle},{atom['vx'] / vx_in:.9f},{cp / vx_in:.9f},{atom['omegay']:.9g},"
          f"{atom['vz'] / vz_in:.9f}")
