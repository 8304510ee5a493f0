"""A model of grainflow's step time on P ranks, built from measured quantities only.

Used by docs/figures/speedup.py; docs/paper_study.md ("Speed-up, measured and projected") states
the model, its inputs and how it was checked.

What is measured:
  - the particle states of a discharge: a run's checkpoints (positions, and each particle's
    springs, which are its contacts: with particles and with walls);
  - the cost of work: each rank's thread CPU time per step against its particles, contacts and
    ghosts, from the diagnostics.csv rows of runs on this machine (ranks that share cores
    still measure their own work: thread CPU time counts only the rank's own running);
  - the cost of messages: point-to-point messages and bytes sent per step, per face neighbour
    and per ghost, from the same rows.

One step on P ranks, rank r holding n_r particles, c_r contacts (pairs with a ghost count on
both ranks, as both evaluate them) and h_r ghosts, with F_r face neighbours:
    compute_r = a n_r + b c_r + g h_r
    comm_r    = latency (m F_r + 2 ceil(log2 P)) + beta h_r / bandwidth
    step(P)   = max_r (compute_r + comm_r)
m and beta are the measured messages per face and bytes per ghost per step (ghost updates, and
the list builds' migration and ghost messages amortised); 2 ceil(log2 P) latencies are the step's
one all-reduce. Static planes (SDD) are placed once, at the first state, with equal particle
counts per slab; dynamic planes (DDD) are placed at every state with equal modelled compute per
slab along each split axis, as grainflow's balancer does on projected weights. Planes are never
closer than one contact cell (the ghost cutoff). The speed-up over a discharge is the sum over
its states (equally spaced in time) of step(1) over the sum of step(P) (Projector).
"""

import glob
import csv
import json
import math
import os
import re
import sys

import h5py
import numpy as np
from scipy.optimize import nnls

WALL_BIT = np.uint64(1) << np.uint64(63)  # a stored partner key with it set is a wall (docs/checkpoint.md)
CELL_PER_RADIUS = 2.001  # engine/cell_grid.hpp: contact_cell_size_m = 2.001 r_max
SKIN_PER_RADIUS = 2 * 0.45  # engine/case_config.hpp: kDefaultSkinFraction of the largest diameter

# Networks: (name, latency s, bandwidth B/s).
ETHERNET_1G = ("1 Gbit/s Ethernet (the paper's): 50 us, 110 MB/s", 50e-6, 110e6)
INFINIBAND = ("InfiniBand: 2 us, 10 GB/s", 2e-6, 10e9)


class State:
    """One checkpoint: positions, the particle-particle contact pairs and wall contacts."""

    def __init__(self, path):
        with h5py.File(path, "r") as f:
            self.path = path
            self.time_s = float(f.attrs["time_s"])
            self.lo = np.asarray(f.attrs["domain_min_m"], dtype=float)
            self.hi = np.asarray(f.attrs["domain_max_m"], dtype=float)
            self.x = f["particles/x"][...]
            ids = f["particles/id"][...].astype(np.uint64)
            radius = f["particles/radius"][...]
            count = f["contacts/count"][...].astype(np.int64)
            partner = f["contacts/partner"][...].astype(np.uint64)
        self.n = len(self.x)
        # The ghost cutoff, one contact cell plus the default skin (engine/simulation.cpp).
        self.cutoff_m = (CELL_PER_RADIUS + SKIN_PER_RADIUS) * float(radius.max())
        owner = np.repeat(np.arange(self.n), count)
        wall = (partner & WALL_BIT) != 0
        self.wall_contacts = np.bincount(owner[wall], minlength=self.n)
        order = np.argsort(ids)
        j = order[np.searchsorted(ids[order], partner[~wall])]
        self.pairs = np.stack([owner[~wall], j])
        self.contacts_per_particle = self.wall_contacts + np.bincount(
            self.pairs.ravel(), minlength=self.n)


def discharge_states(run_dir, opened_s):
    """The run's filled.h5 and checkpoints from the gate's opening on, in time order."""
    paths = glob.glob(os.path.join(run_dir, "checkpoint-*.h5"))
    filled = os.path.join(run_dir, "filled.h5")
    if os.path.isfile(filled):
        paths.append(filled)
    states = []
    for path in paths:
        with h5py.File(path, "r") as f:
            t = float(f.attrs["time_s"])
        if t >= opened_s - 1e-9:
            states.append((t, path))
    if len(states) < 2:
        sys.exit(f"{run_dir}: fewer than two checkpoints after the opening at t = {opened_s} s")
    return [State(path) for _, path in sorted(states)]


# --- the measured costs ----------------------------------------------------------------------

def read_run(run_dir):
    """A run's summary.json and its diagnostics.csv rows (dicts of strings)."""
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(run_dir, "diagnostics.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return summary, rows


def rank_rows(run_dir):
    """(particles, contacts, ghosts, compute_s, comm_s, messages, bytes, faces) per rank and row
    of a run's diagnostics.csv, for rows after the first (which has no window); and the summary."""
    summary, rows = read_run(run_dir)
    ranks, grid = int(summary["ranks"]), summary["rank_grid"]
    if "ghosts_0" not in rows[0]:
        sys.exit(f"{run_dir}/diagnostics.csv: no ghosts_0 column (a run from before the model)")
    out = []
    for row in rows[1:]:
        for r in range(ranks):
            values = [float(row[f"{c}_{r}"]) for c in
                      ("particles", "contacts", "ghosts", "compute_s", "comm_s", "messages",
                       "message_bytes")]
            out.append(values + [face_neighbours(grid, r)])
    return np.array(out), summary


def face_neighbours(grid, rank):
    """How many face neighbours rank has in a px x py x pz grid (rank = ix + px (iy + py iz))."""
    px, py, pz = grid
    c = (rank % px, (rank // px) % py, rank // (px * py))
    return sum((c[a] > 0) + (c[a] < grid[a] - 1) for a in range(3))


class Costs:
    """a, b, g (s per particle-, contact- and ghost-step) fitted by non-negative least squares
    to the ranks' CPU time per step; m messages per face and beta bytes per ghost per step."""

    def __init__(self, run_dirs):
        data = np.vstack([rank_rows(d)[0] for d in run_dirs])
        work = data[data[:, 3] > 0]
        self.samples = len(work)
        (self.a, self.b, self.g), _ = nnls(work[:, 0:3], work[:, 3])
        fitted = work[:, 0:3] @ np.array([self.a, self.b, self.g])
        self.relative_rms = float(np.sqrt(np.mean((fitted / work[:, 3] - 1) ** 2)))
        sending = data[data[:, 7] > 0]
        self.messages_per_face = float(sending[:, 5].sum() / sending[:, 7].sum())
        # What a rank sends its neighbours is, summed over ranks, what they receive as ghosts.
        self.bytes_per_ghost = float(sending[:, 6].sum() / max(sending[:, 2].sum(), 1.0))

    def describe(self):
        return (f"a = {self.a * 1e9:.1f} ns per particle-step, b = {self.b * 1e9:.1f} ns per "
                f"contact-step, g = {self.g * 1e9:.1f} ns per ghost-step ({self.samples} rank "
                f"samples, relative rms {100 * self.relative_rms:.1f} %); "
                f"{self.messages_per_face:.2f} messages per face and "
                f"{self.bytes_per_ghost:.0f} B per ghost per step")


# --- decomposition -----------------------------------------------------------------------------

def balanced_planes(coord, weight, lo, hi, parts, min_width):
    """parts + 1 planes splitting the weights into equal shares, at least min_width apart."""
    order = np.argsort(coord)
    c, w = coord[order], np.cumsum(weight[order])
    planes = [lo]
    for k in range(1, parts):
        at = c[min(np.searchsorted(w, w[-1] * k / parts), len(c) - 1)]
        # Room for the boxes still to come, and one cell from the last plane.
        at = min(max(at, planes[-1] + min_width), hi - (parts - k) * min_width)
        planes.append(at)
    planes.append(hi)
    return np.array(planes)


def place_planes(state, grid, weight):
    return [balanced_planes(state.x[:, a], weight, state.lo[a], state.hi[a], grid[a],
                            state.cutoff_m) if grid[a] > 1 else
            np.array([state.lo[a], state.hi[a]]) for a in range(3)]


def owners(state, grid, planes):
    coords = [np.clip(np.searchsorted(planes[a], state.x[:, a], side="right") - 1, 0, grid[a] - 1)
              for a in range(3)]
    return coords[0] + grid[0] * (coords[1] + grid[1] * coords[2]), coords


def rank_counts(state, grid, planes):
    """Per rank: particles, contacts (a pair with a ghost counts on both ranks) and ghosts."""
    ranks = grid[0] * grid[1] * grid[2]
    owner, coords = owners(state, grid, planes)
    n = np.bincount(owner, minlength=ranks)
    oi, oj = owner[state.pairs[0]], owner[state.pairs[1]]
    c = (np.bincount(owner, weights=state.wall_contacts, minlength=ranks)
         + np.bincount(oi, minlength=ranks) + np.bincount(oj[oj != oi], minlength=ranks))
    ghosts = np.zeros(ranks)
    cut = state.cutoff_m
    # A particle is a ghost of every box whose cutoff-widened extent holds it, but its own.
    near = []
    for a in range(3):
        p, x = planes[a], state.x[:, a]
        k = coords[a]
        lo_near = (k > 0) & (x < p[np.maximum(k, 0)] + cut)  # near the box below on this axis
        hi_near = (k < grid[a] - 1) & (x >= p[np.minimum(k + 1, grid[a])] - cut)
        near.append((lo_near, hi_near))
    for d in np.ndindex(3, 3, 3):
        offset = np.array(d) - 1
        if not offset.any():
            continue
        mask = np.ones(state.n, dtype=bool)
        for a in range(3):
            if offset[a] == -1:
                mask &= near[a][0]
            elif offset[a] == 1:
                mask &= near[a][1]
        if not mask.any():
            continue
        target = [coords[a][mask] + offset[a] for a in range(3)]
        rank = target[0] + grid[0] * (target[1] + grid[1] * target[2])
        ghosts += np.bincount(rank, minlength=ranks)
    return n, c, ghosts


# --- the step ----------------------------------------------------------------------------------

def step_time_s(counts, grid, costs, network):
    n, c, h = counts
    ranks = len(n)
    _, latency, bandwidth = network
    compute = costs.a * n + costs.b * c + costs.g * h
    faces = np.array([face_neighbours(grid, r) for r in range(ranks)])
    allreduce = 2 * math.ceil(math.log2(ranks)) * latency if ranks > 1 else 0.0
    comm = latency * costs.messages_per_face * faces + costs.bytes_per_ghost * h / bandwidth
    comm = comm + allreduce if ranks > 1 else comm * 0
    total = compute + comm
    return float(total.max()), compute


def per_particle_weight(state, costs):
    return costs.a + costs.b * state.contacts_per_particle


class Projector:
    """The model on a discharge's states: planes placed and ranks counted once per grid and
    mode, then timed for any network."""

    def __init__(self, states, costs):
        self.states, self.costs = states, costs
        self._counts = {}

    def counts(self, grid, mode):
        """Per state: (particles, contacts, ghosts) per rank, with static planes (equal counts
        at the first state, kept) or dynamic ones (equal modelled work at each state)."""
        key = (tuple(grid), mode)
        if key not in self._counts:
            static = place_planes(self.states[0], grid, np.ones(self.states[0].n))
            self._counts[key] = [
                rank_counts(s, grid, static if mode == "static" else
                            place_planes(s, grid, per_particle_weight(s, self.costs)))
                for s in self.states]
        return self._counts[key]

    def step_times(self, grid, mode, network):
        """Per state: (step time, each rank's compute time)."""
        return [step_time_s(c, grid, self.costs, network) for c in self.counts(grid, mode)]

    def speedup(self, grid, mode, network):
        serial = sum(t for t, _ in self.step_times((1, 1, 1), "static", network))
        return serial / sum(t for t, _ in self.step_times(grid, mode, network))

    def imbalance_over_discharge(self, grid, mode):
        """Sum over states of the slowest rank's compute over the sum of the mean rank's."""
        computes = [c for _, c in self.step_times(grid, mode, INFINIBAND)]
        return float(sum(c.max() for c in computes) / sum(c.mean() for c in computes))

    def mean_imbalance(self, grid, mode):
        return float(np.mean([c.max() / c.mean() for _, c in self.step_times(grid, mode, INFINIBAND)]))

    def ghost_fraction(self, grid, mode):
        return float(np.mean([h.sum() / s.n for (_, _, h), s in zip(self.counts(grid, mode),
                                                                      self.states)]))


def slabs(ranks, axis=2):
    grid = [1, 1, 1]
    grid[axis] = ranks
    return tuple(grid)


def parse_grid(text):
    m = re.fullmatch(r"(\d+)x(\d+)x(\d+)", text)
    if not m:
        raise ValueError(f"a grid is PXxPYxPZ, got {text!r}")
    return tuple(int(g) for g in m.groups())
