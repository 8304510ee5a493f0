"""Reopens the extracts of a run with ParaView's own readers and checks them against the case.

Run under pvpython (ParaView's Python; the python3 on PATH may not import paraview):
  pvpython check_extracts.py EXTRACTS_DIR --particles N --ranks R --layers L
      --diameter DMIN DMAX --domain XMIN YMIN ZMIN XMAX YMAX ZMAX --calls K [--gate-opens]

Checks, for particles.pvd, boxes.pvd and walls.pvd as ParaView opens them (File > Open):
  - each lists K time steps, increasing, the first at t = 0;
  - at every time: N particles summed over the ranks' pieces, with N distinct ids (the same ids
    every time), radii within [DMIN/2, DMAX/2], layers in [0, L), ranks in [0, R), positions in
    the domain, and velocity, angular_velocity and contacts arrays;
  - at every time: R boxes of 6 faces inside the domain whose volumes add up to the domain's,
    each box's "particles" equal to the number of particles that carry its rank;
  - the walls are there at t = 0 and, with --gate-opens, fewer at the end (the gate is gone).
Prints what failed; exits 0 when everything holds, 1 otherwise.
"""
import argparse
import os
import sys

from paraview import servermanager
from paraview.simple import OpenDataFile


def leaves(data):
    """The datasets in `data` (itself, or the leaves of a composite dataset)."""
    if data is None:
        return []
    if not data.IsA("vtkCompositeDataSet"):
        return [data]
    out = []
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        out.append(it.GetCurrentDataObject())
        it.GoToNextItem()
    return out


def read_all(pvd):
    """(times, [datasets at each time]) of a .pvd file, as ParaView's reader gives them."""
    reader = OpenDataFile(pvd)
    if reader is None:
        return None, None
    steps = reader.TimestepValues
    try:
        times = [float(t) for t in steps]
    except TypeError:  # a single time step comes as a number
        times = [float(steps)]
    datasets = []
    for t in times:
        reader.UpdatePipeline(t)
        datasets.append(leaves(servermanager.Fetch(reader)))
    return times, datasets


def values(array):
    n = array.GetNumberOfTuples() * array.GetNumberOfComponents()
    return [array.GetValue(i) for i in range(n)]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("extracts")
    parser.add_argument("--particles", type=int, required=True)
    parser.add_argument("--ranks", type=int, required=True)
    parser.add_argument("--layers", type=int, required=True)
    parser.add_argument("--diameter", type=float, nargs=2, required=True)
    parser.add_argument("--domain", type=float, nargs=6, required=True)
    parser.add_argument("--calls", type=int, required=True)
    parser.add_argument("--gate-opens", action="store_true")
    a = parser.parse_args()
    failures = []

    def check(ok, message):
        if not ok:
            failures.append(message)
        return ok

    lo, hi = a.domain[:3], a.domain[3:]
    eps = 1e-9 * max(h - l for l, h in zip(lo, hi))
    domain_volume = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])

    series = {}
    for channel in ("particles", "boxes", "walls"):
        pvd = os.path.join(a.extracts, channel + ".pvd")
        if not check(os.path.isfile(pvd), "%s is missing" % pvd):
            continue
        times, datasets = read_all(pvd)
        if not check(times is not None, "ParaView cannot open %s" % pvd):
            continue
        check(len(times) == a.calls, "%s lists %d times, expected %d" % (pvd, len(times), a.calls))
        check(all(t1 > t0 for t0, t1 in zip(times, times[1:])), "%s: times not increasing" % pvd)
        check(times and abs(times[0]) < 1e-12, "%s: the first time is not 0" % pvd)
        series[channel] = (times, datasets)
        print("check_extracts: %s: %d times from %g to %g s" % (
            pvd, len(times), times[0] if times else 0, times[-1] if times else 0))

    first_ids = None
    for k, pieces in enumerate(series.get("particles", ([], []))[1]):
        t = series["particles"][0][k]
        n = sum(p.GetNumberOfPoints() for p in pieces)
        if not check(n == a.particles, "t = %g: %d particles, expected %d" % (t, n, a.particles)):
            continue
        ids, per_rank = [], [0] * a.ranks
        for p in pieces:
            if p.GetNumberOfPoints() == 0:
                continue
            pd = p.GetPointData()
            for name, components in (("velocity", 3), ("angular_velocity", 3), ("contacts", 1)):
                arr = pd.GetArray(name)
                check(arr is not None and arr.GetNumberOfComponents() == components,
                      "t = %g: no %d-component array %s" % (t, components, name))
            ids += values(pd.GetArray("id"))
            r_min, r_max = pd.GetArray("radius").GetRange()
            check(r_min >= a.diameter[0] / 2 - 1e-12 and r_max <= a.diameter[1] / 2 + 1e-12,
                  "t = %g: radii %g..%g outside the case's diameters" % (t, r_min, r_max))
            l_min, l_max = pd.GetArray("layer").GetRange()
            check(l_min >= 0 and l_max < a.layers, "t = %g: layers %g..%g" % (t, l_min, l_max))
            for r in values(pd.GetArray("rank")):
                if check(0 <= r < a.ranks, "t = %g: rank %d" % (t, r)):
                    per_rank[int(r)] += 1
            b = p.GetBounds()
            check(all(b[2 * i] >= lo[i] - eps and b[2 * i + 1] <= hi[i] + eps for i in range(3)),
                  "t = %g: particles outside the domain (bounds %s)" % (t, b))
        check(len(set(ids)) == a.particles, "t = %g: %d distinct ids" % (t, len(set(ids))))
        if first_ids is None:
            first_ids = set(ids)
        check(set(ids) == first_ids, "t = %g: not the ids of t = 0" % t)

        # The boxes at the same time: they tile the domain, and count the particles alike.
        if "boxes" not in series or k >= len(series["boxes"][1]):
            continue
        boxes = series["boxes"][1][k]
        faces = sum(b.GetNumberOfCells() for b in boxes)
        check(faces == 6 * a.ranks, "t = %g: %d box faces, expected %d" % (t, faces, 6 * a.ranks))
        volume = 0.0
        for b in boxes:
            if b.GetNumberOfCells() == 0:
                continue
            x = b.GetBounds()
            volume += (x[1] - x[0]) * (x[3] - x[2]) * (x[5] - x[4])
            check(all(x[2 * i] >= lo[i] - eps and x[2 * i + 1] <= hi[i] + eps for i in range(3)),
                  "t = %g: a box outside the domain: %s" % (t, x))
            rank = int(b.GetCellData().GetArray("rank").GetValue(0))
            count = int(b.GetCellData().GetArray("particles").GetValue(0))
            check(0 <= rank < a.ranks and count == per_rank[rank],
                  "t = %g: box of rank %d says %d particles, %d carry its rank" % (
                      t, rank, count, per_rank[rank] if 0 <= rank < a.ranks else -1))
        check(abs(volume - domain_volume) <= 1e-9 * domain_volume,
              "t = %g: boxes' volume %g, domain's %g" % (t, volume, domain_volume))

    walls = series.get("walls", ([], []))[1]
    if walls:
        first = sum(w.GetNumberOfCells() for w in walls[0])
        last = sum(w.GetNumberOfCells() for w in walls[-1])
        check(first > 0, "no walls at t = 0")
        if a.gate_opens:
            check(last < first, "walls at the end: %d, at t = 0: %d (the gate should be gone)" % (
                last, first))

    for f in failures:
        print("check_extracts: FAIL: " + f)
    print("check_extracts: " + ("OK" if not failures else "FAILED (%d)" % len(failures)))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
