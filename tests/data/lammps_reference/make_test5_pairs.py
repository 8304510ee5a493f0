#!/usr/bin/env python3
"""Writes test5_pairs.data: Chung & Ooi (2011) Test 5, pairs of identical Al2O3 spheres.

Pair k: spheres 2k-1 and 2k (d = 5 mm, rho = 4000 kg/m^3) 20 um apart on a line along x, each at
2.5 m/s towards the other (relative normal velocity 5 m/s) and at +-v_t/2 along z (relative
tangential velocity v_t); pairs 10 mm apart along y. LAMMPS' read_data and grainflow read it.
"""
RELATIVE_VT = [0.5, 1.0, 2.0, 4.0, 6.0, 10.0, 15.0, 20.0]  # m/s
DIAMETER = 5.0e-3
DENSITY = 4000.0
HALF_GAP = 1.0e-5  # m
SPACING = 10.0e-3  # m, along y


def main():
    n = 2 * len(RELATIVE_VT)
    lines = ["Chung & Ooi Test 5 pairs (atom style sphere: id type diameter density x y z)", "",
             f"{n} atoms", "1 atom types", "", "-0.02 0.02 xlo xhi",
             f"-0.01 {SPACING * len(RELATIVE_VT):.6g} ylo yhi", "-0.01 0.01 zlo zhi", "",
             "Atoms # sphere", ""]
    x = round(DIAMETER / 2 + HALF_GAP, 12)
    for k in range(len(RELATIVE_VT)):
        y = round(SPACING * k, 12)
        lines.append(f"{2 * k + 1} 1 {DIAMETER!r} {DENSITY!r} {-x!r} {y!r} 0")
        lines.append(f"{2 * k + 2} 1 {DIAMETER!r} {DENSITY!r} {x!r} {y!r} 0")
    lines += ["", "Velocities", ""]
    for k, vt in enumerate(RELATIVE_VT):
        lines.append(f"{2 * k + 1} 2.5 0 {vt / 2!r} 0 0 0")
        lines.append(f"{2 * k + 2} -2.5 0 {-vt / 2!r} 0 0 0")
    with open("test5_pairs.data", "w") as out:
        out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
