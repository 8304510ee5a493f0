#!/usr/bin/python3
"""Speed-up of static (SDD) and dynamic (DDD) planes, measured and projected (the paper's
Figures 4-5), and the topology comparison at scale; from run directories' own files only.

Usage:
    docs/figures/speedup.py --case NAME STATES_DIR MAX_RANKS [--case ...]
                            --fit RUN_DIR [RUN_DIR ...]
                            [--measured NAME RANKS RUN_DIR[,RUN_DIR...]] ...
                            [--check RUN_DIR ...] [--grids NAME PXxPYxPZ,...] [--out DIR]

--case      a discharge to project: STATES_DIR holds its checkpoints (filled.h5 and
            checkpoint-*.h5 from the opening on) and summary.json; ranks 1..MAX_RANKS.
--fit       runs whose diagnostics.csv rows give the costs (scaling_model.Costs).
--measured  runs of a window of NAME restarted from one checkpoint with static planes, on RANKS
            ranks (several: the median of their particle_steps_per_second); with RANKS 1 and
            2, the measured 2-rank speed-up is drawn and set against the model's on that state.
--check     runs restarted from a checkpoint with static planes: the model's particles,
            contacts and ghosts per rank and its imbalance against the run's own rows.
--check-discharge NAME MODE RUN_DIR
            a whole discharge of NAME with MODE (static or dynamic) planes: the
            model's imbalance over the discharge (sum over states of the slowest rank's compute
            over the sum of the mean) against the run's (the same sums over its rows).
--grids     the rank grids NAME is compared on at MAX_RANKS (default: slabs along z and two
            grids close to square / cube).
Writes speedup.png, topology.png and scaling_model.json into DIR (default docs/figures), and
prints the tables.
"""

import argparse
import json
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scaling_model as model  # noqa: E402

NETWORKS = (model.ETHERNET_1G, model.INFINIBAND)
# What the paper says of its speed-ups (Markauskas et al.), drawn as notes beside the curves.
PAPER_NOTES = {
    16: "paper, 100k: DDD near-linear for few processes; speed-up drops at 16",
    48: "paper, 300k: DDD keeps scaling; a slight drop at 48",
}


def rank_counts_up_to(max_ranks):
    ranks, p = [], 1
    while p <= max_ranks:
        ranks.append(p)
        p *= 2
    for extra in (24, 48):
        if extra <= max_ranks and extra not in ranks:
            ranks.append(extra)
    return sorted(ranks)


def default_grids(ranks):
    options = {16: [(1, 1, 16), (2, 2, 4), (4, 4, 1)], 48: [(1, 1, 48), (2, 2, 12), (4, 4, 3)]}
    return options.get(ranks, [(1, 1, ranks)])


def median_rate(dirs):
    rates = []
    for d in dirs:
        with open(os.path.join(d, "summary.json")) as f:
            rates.append(float(json.load(f)["particle_steps_per_second"]))
    return statistics.median(rates), min(rates), max(rates)


def check_run(run_dir, costs):
    """The model on a restarted run's own start: counts per rank at its first row, and the
    imbalance of its measured compute times over its rows."""
    data, summary = model.rank_rows(run_dir)
    restart = summary.get("restarted_from")
    if not restart:
        sys.exit(f"{run_dir}: --check needs a run restarted from a checkpoint")
    state = model.State(restart)
    grid = tuple(summary["rank_grid"])
    ranks = int(summary["ranks"])
    # A restart splits the planes afresh at equal counts: the model's static planes.
    projector = model.Projector([state], costs)
    n, c, h = projector.counts(grid, "static")[0]
    # diagnostics rows after the first, rank-major within a row: mean compute per rank.
    measured = data[:, 3].reshape(-1, ranks).mean(axis=0)
    first, second = model.read_run(run_dir)[1][:2]
    # Particles and ghosts as the restart placed them; contacts are counted by the first force
    # evaluation, so from the first window's row.
    at_start = {k: [float(row[f"{k}_{r}"]) for r in range(ranks)]
                for k, row in (("particles", first), ("ghosts", first), ("contacts", second))}
    return {
        "run": run_dir, "grid": list(grid), "time_s": state.time_s,
        "particles": {"model": n.tolist(), "measured": at_start["particles"]},
        "contacts": {"model": c.tolist(), "measured": at_start["contacts"]},
        "ghosts": {"model": h.tolist(), "measured": at_start["ghosts"]},
        "imbalance": {"model": projector.imbalance_over_discharge(grid, "static"),
                      "measured": float(measured.max() / measured.mean())},
    }


def discharge_imbalance(summary, rows):
    """Sum over a run's rows after the opening of steps x the slowest rank's compute per step,
    over the same sum of the mean rank's."""
    ranks, opened_s = int(summary["ranks"]), float(summary["gate_open_time_s"])
    slowest = mean = 0.0
    for before, row in zip(rows, rows[1:]):
        if float(row["time_s"]) <= opened_s + 1e-9:
            continue
        steps = int(row["step"]) - int(before["step"])
        compute = [float(row[f"compute_s_{r}"]) for r in range(ranks)]
        slowest += steps * max(compute)
        mean += steps * sum(compute) / ranks
    return slowest / mean


def check_discharge(run_dir, mode, projector):
    summary, rows = model.read_run(run_dir)
    grid = tuple(summary["rank_grid"])
    return {"run": run_dir, "grid": list(grid), "mode": mode, "imbalance_over_discharge": {
        "model": projector.imbalance_over_discharge(grid, mode),
        "measured": float(discharge_imbalance(summary, rows))}}


def speedup_figure(cases, curves, measured, path):
    fig, axes = plt.subplots(1, len(cases), figsize=(6.4 * len(cases), 4.6), squeeze=False)
    for ax, (name, _, max_ranks) in zip(axes[0], cases):
        ranks = rank_counts_up_to(max_ranks)
        ax.plot(ranks, ranks, color="0.6", lw=1, label="ideal")
        for (mode, network), values in curves[name].items():
            style = "-" if mode == "dynamic" else "--"
            color = "tab:blue" if network == NETWORKS[0][0] else "tab:orange"
            label = f"{'DDD' if mode == 'dynamic' else 'SDD'}, {network.split(':')[0]}"
            ax.plot(ranks, values, style, color=color, marker="o", ms=3, label=label)
        if name in measured:
            value, model_value, t = measured[name]
            ax.plot([2], [value], "k*", ms=12, label=f"measured here, 2 ranks (t = {t:.2f} s)")
            ax.plot([2], [model_value], "ks", mfc="none", ms=8, label="model, same window")
        ax.set_xlabel("ranks")
        ax.set_ylabel("speed-up over 1 rank")
        ax.set_title(f"{name}: projected over the discharge")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", loc="upper left")
        note = PAPER_NOTES.get(max_ranks)
        if note:
            ax.text(0.98, 0.03, note, transform=ax.transAxes, ha="right", fontsize="small",
                    style="italic")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def topology_figure(topology, path):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    labels, ghost, imbalance, speed = [], [], [], {n[0]: [] for n in NETWORKS}
    for name, rows in topology.items():
        for row in rows:
            labels.append(f"{name}\n{'x'.join(map(str, row['grid']))}")
            ghost.append(100 * row["ghost_fraction"])
            imbalance.append(row["imbalance"])
            for network in NETWORKS:
                speed[network[0]].append(row["speedup"][network[0]])
    x = np.arange(len(labels))
    for ax, values, title in ((axes[0], ghost, "ghosts (% of the particles)"),
                              (axes[1], imbalance, "imbalance, max / mean compute (DDD)")):
        ax.bar(x, values, color="tab:blue")
        ax.set_title(title)
    for k, (network, values) in enumerate(speed.items()):
        axes[2].bar(x + (k - 0.5) * 0.4, values, width=0.4, label=network.split(":")[0],
                    color="tab:blue" if k == 0 else "tab:orange")
    axes[2].set_title("DDD speed-up over the discharge")
    axes[2].legend(fontsize="small")
    for ax in axes:
        ax.set_xticks(x, labels, fontsize="small")
        ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", nargs=3, action="append", required=True,
                        metavar=("NAME", "STATES_DIR", "MAX_RANKS"))
    parser.add_argument("--fit", nargs="+", required=True)
    parser.add_argument("--measured", nargs=3, action="append", default=[],
                        metavar=("NAME", "RANKS", "RUN_DIRS"))
    parser.add_argument("--check", nargs="+", default=[])
    parser.add_argument("--check-discharge", nargs=3, action="append", default=[],
                        metavar=("NAME", "MODE", "RUN_DIR"))
    parser.add_argument("--grids", nargs=2, action="append", default=[], metavar=("NAME", "GRIDS"))
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--out", default=here)
    args = parser.parse_args(argv)

    costs = model.Costs(args.fit)
    print("costs:", costs.describe())
    report = {"costs": vars(costs), "networks": [list(n) for n in NETWORKS], "cases": {},
              "checks": [check_run(d, costs) for d in args.check]}
    for check in report["checks"]:
        print(f"check {check['run']} ({'x'.join(map(str, check['grid']))}, t = "
              f"{check['time_s']:.3f} s): imbalance model {check['imbalance']['model']:.3f}, "
              f"measured {check['imbalance']['measured']:.3f}; ghosts model "
              f"{sum(check['ghosts']['model']):.0f}, measured {sum(check['ghosts']['measured']):.0f}")

    measured_speedup, measured_state = {}, {}
    by_name = {}
    for name, ranks, dirs in args.measured:
        by_name.setdefault(name, {})[int(ranks)] = median_rate(dirs.split(","))
        with open(os.path.join(dirs.split(",")[0], "summary.json")) as f:
            measured_state[name] = json.load(f)["restarted_from"]
    for name, rates in by_name.items():
        if 1 in rates and 2 in rates:
            measured_speedup[name] = rates[2][0] / rates[1][0]
            print(f"{name}: measured 2-rank speed-up {measured_speedup[name]:.3f} (medians "
                  f"{rates[1][0]:.4g} and {rates[2][0]:.4g} particle-steps/s)")

    cases = [(name, d, int(p)) for name, d, p in args.case]
    grids_of = {name: [model.parse_grid(g) for g in text.split(",")] for name, text in args.grids}
    curves, topology, measured_points = {}, {}, {}
    for name, states_dir, max_ranks in cases:
        with open(os.path.join(states_dir, "summary.json")) as f:
            opened = float(json.load(f)["gate_open_time_s"])
        states = model.discharge_states(states_dir, opened)
        projector = model.Projector(states, costs)
        print(f"{name}: {len(states)} states, t = {states[0].time_s:.3f}-{states[-1].time_s:.3f} s")
        curves[name] = {}
        table = {}
        for mode in ("static", "dynamic"):
            for network in NETWORKS:
                values = [projector.speedup(model.slabs(p), mode, network)
                          for p in rank_counts_up_to(max_ranks)]
                curves[name][(mode, network[0])] = values
                table[f"{mode}, {network[0]}"] = dict(zip(rank_counts_up_to(max_ranks), values))
                print(f"  {mode:7s} {network[0].split(':')[0]:17s} " +
                      " ".join(f"{p}:{v:.2f}" for p, v in zip(rank_counts_up_to(max_ranks), values)))
        if name in measured_speedup:
            # The windows restart with planes at equal counts: the model's static planes on
            # that state. On one node the messages cost what InfiniBand's would, or less.
            window_state = model.State(measured_state[name])
            projected_2 = model.Projector([window_state], costs).speedup(
                model.slabs(2), "static", model.INFINIBAND)
            table["2 ranks at t = %.3f s: measured, projected" % window_state.time_s] = [
                measured_speedup[name], projected_2]
            measured_points[name] = (measured_speedup[name], projected_2, window_state.time_s)
            print(f"  2 ranks at t = {window_state.time_s:.3f} s: measured "
                  f"{measured_speedup[name]:.3f}, model {projected_2:.3f}")
        rows = []
        for grid in grids_of.get(name, default_grids(max_ranks)):
            rows.append({
                "grid": list(grid),
                "ghost_fraction": projector.ghost_fraction(grid, "dynamic"),
                "imbalance": projector.mean_imbalance(grid, "dynamic"),
                "speedup": {n[0]: projector.speedup(grid, "dynamic", n) for n in NETWORKS},
            })
            print(f"  grid {'x'.join(map(str, grid))}: ghosts {100 * rows[-1]['ghost_fraction']:.1f} %,"
                  f" imbalance {rows[-1]['imbalance']:.3f}, speed-up " +
                  ", ".join(f"{v:.2f}" for v in rows[-1]["speedup"].values()))
        topology[name] = rows
        report["cases"][name] = {"states": [s.path for s in states], "speedup": table,
                                 "topology": rows}
        for check_name, mode, run_dir in args.check_discharge:
            if check_name != name:
                continue
            check = check_discharge(run_dir, mode, projector)
            report["checks"].append(check)
            value = check["imbalance_over_discharge"]
            print(f"  check {run_dir} ({check['mode']}, {'x'.join(map(str, check['grid']))}): "
                  f"imbalance over the discharge model {value['model']:.3f}, measured "
                  f"{value['measured']:.3f}")

    os.makedirs(args.out, exist_ok=True)
    speedup_figure(cases, curves, measured_points, os.path.join(args.out, "speedup.png"))
    topology_figure(topology, os.path.join(args.out, "topology.png"))
    with open(os.path.join(args.out, "scaling_model.json"), "w") as f:
        json.dump(report, f, indent=1, default=str)
    for name in ("speedup.png", "topology.png", "scaling_model.json"):
        print(os.path.join(args.out, name))


if __name__ == "__main__":
    main(sys.argv[1:])
