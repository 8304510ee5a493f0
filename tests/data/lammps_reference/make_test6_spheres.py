#!/usr/bin/env python3
"""Writes test6_spheres.data: the Chung & Ooi (2011) Test 6 spheres, one per incident angle.

Al2O3 spheres (d = 5 mm, rho = 4000 kg/m^3) 20 um above a plane at z = 0, each striking it at
3.9 m/s and its own angle from the normal, 10 mm apart along y so that they never meet. Atom
style sphere with a Velocities section: LAMMPS' read_data and grainflow read the same file.
"""
import math

ANGLES_DEG = [1, 2, 5, 10, 15, 20, 30, 40, 50, 60, 70, 80]
SPEED = 3.9           # m/s
DIAMETER = 5.0e-3     # m
DENSITY = 4000.0      # kg/m^3
GAP = 2.0e-5          # m, between sphere and plane at t = 0
SPACING = 10.0e-3     # m, along y

def main():
    lines = ["Chung & Ooi Test 6 spheres (atom style sphere: id type diameter density x y z)", "",
             f"{len(ANGLES_DEG)} atoms", "1 atom types", "",
             "-0.01 0.01 xlo xhi", f"-0.01 {SPACING * len(ANGLES_DEG):.6g} ylo yhi",
             "-0.001 0.02 zlo zhi", "", "Atoms # sphere", ""]
    for k, _ in enumerate(ANGLES_DEG, start=1):
        lines.append(f"{k} 1 {DIAMETER!r} {DENSITY!r} 0 {round(SPACING * (k - 1), 12)!r} "
                     f"{round(DIAMETER / 2 + GAP, 12)!r}")
    lines += ["", "Velocities", ""]
    for k, angle in enumerate(ANGLES_DEG, start=1):
        a = math.radians(angle)
        lines.append(f"{k} {SPEED * math.sin(a)!r} 0 {-SPEED * math.cos(a)!r} 0 0 0")
    with open("test6_spheres.data", "w") as out:
        out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
