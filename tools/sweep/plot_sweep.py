#!/usr/bin/python3
"""Plots a sweep's headline metrics against each of its axes.

    plot_sweep.py RESULTS.csv OUT_DIR --axis NAME [--axis NAME ...] --metric PATH [--metric PATH ...]

RESULTS.csv is `gpmpc-sweep collect`'s table. One PNG per metric,
OUT_DIR/<metric>.png, with one panel per axis: every run that has a summary
as a dot at its value of the axis (the axis' values in the sweep's order),
and the mean over the other axes as a line. Runs without a summary are left
out and counted in the title.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    parser.add_argument("out_dir")
    parser.add_argument("--axis", action="append", required=True)
    parser.add_argument("--metric", action="append", required=True)
    args = parser.parse_args()

    with open(args.results, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit("plot_sweep: no runs in " + args.results)
    os.makedirs(args.out_dir, exist_ok=True)
    # The axis' values in the order the plan lists the runs: the sweep's order.
    order = {a: list(dict.fromkeys(r[a] for r in rows)) for a in args.axis}

    for metric in args.metric:
        # Wider panels for axes with many values; long labels turned.
        widths = [max(3.0, 0.32 * len(order[a])) for a in args.axis]
        fig, panels = plt.subplots(1, len(args.axis), figsize=(sum(widths) + 1.2 * len(widths), 4.2), squeeze=False,
                                   gridspec_kw={"width_ratios": widths})
        missing = sum(1 for r in rows if r["status"] != "ok" or r.get(metric, "") == "")
        for panel, axis in zip(panels[0], args.axis):
            labels = order[axis]
            xs, ys, means = [], [], []
            for i, label in enumerate(labels):
                values = [float(r[metric]) for r in rows
                          if r[axis] == label and r["status"] == "ok" and r.get(metric, "") != ""]
                # A small offset per run, so that equal values stay visible.
                for k, v in enumerate(values):
                    xs.append(i + 0.25 * ((k + 0.5) / len(values) - 0.5))
                    ys.append(v)
                means.append(sum(values) / len(values) if values else float("nan"))
            panel.plot(xs, ys, "o", color="tab:blue", alpha=0.45, markersize=4, label="runs")
            panel.plot(range(len(labels)), means, "-", color="tab:red", linewidth=1.5, label="mean")
            panel.set_xticks(range(len(labels)))
            turned = sum(len(label) for label in labels) > 6 * widths[args.axis.index(axis)]
            panel.set_xticklabels(labels, rotation=45 if turned else 0, ha="right" if turned else "center",
                                  fontsize=7 if len(labels) > 12 else 9)
            panel.set_xlabel(axis)
            panel.set_ylabel(metric)
            panel.grid(True, alpha=0.3)
        panels[0][0].legend(fontsize=8)
        title = metric + (f" ({missing} runs without it left out)" if missing else "")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        fig.savefig(os.path.join(args.out_dir, metric.replace("/", "_") + ".png"), dpi=110)
        plt.close(fig)
    print(f"plot_sweep: {len(args.metric)} plots in {args.out_dir}", file=sys.stderr)


if __name__ == "__main__":
    main()
