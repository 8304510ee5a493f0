#!/usr/bin/env python3
"""Reduces a final.dump of in.test5 to CSV rows: model, relative v_t, and sphere 2k-1's rebound
(vx, vz, wy); sphere 2k mirrors it."""
import sys

from make_test5_pairs import RELATIVE_VT

model, dump = sys.argv[1], sys.argv[2]
with open(dump) as f:
    lines = f.read().splitlines()
header = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
names = lines[header].split()[2:]
for row in lines[header + 1:]:
    atom = dict(zip(names, map(float, row.split())))
    if int(atom["id"]) % 2 == 0:
        continue
    vt = RELATIVE_VT[(int(atom["id"]) - 1) // 2]
    print(f"{model},{vt},{atom['vx']:.9g},{atom['vz']:.9g},{atom['omegay']:.9g}")
