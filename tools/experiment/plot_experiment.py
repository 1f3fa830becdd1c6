"""Plots of a gpmpc-experiment run from its log.csv and summary.json.

    plot_experiment.py DIR                  -> DIR/joint_tracking.png, or
                                               DIR/task_path.png, DIR/task_tracking.png
    plot_experiment.py --compare A B --out PNG   two runs of the same kind

Run with /usr/bin/python3 (Debian's, which has matplotlib).
"""
import argparse
import csv
import json
import os
import re
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402
import numpy as np  # noqa: E402

# The forbidden side of a limit: light red, hatched.
FORBIDDEN = dict(facecolor=(1.0, 0.85, 0.85, 0.45), edgecolor=(0.85, 0.2, 0.2, 0.5),
                 hatch="///", linewidth=0, zorder=0)
LIMIT_LINE = dict(color="tab:red", lw=1, ls="--", zorder=1)
# The two runs of the paper's Fig. 2.
RUN_COLOURS = ["tab:red", "tab:green"]


def load(directory):
    with open(os.path.join(directory, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(directory, "log.csv")) as f:
        rows = list(csv.DictReader(f))
    columns = {}
    for key in rows[0]:
        try:
            columns[key] = np.array([float(r[key]) for r in rows])
        except ValueError:
            columns[key] = np.array([r[key] for r in rows])
    return summary, columns


def outputs(columns):
    return [k[2:] for k in columns if k.startswith("y_")]


def joints(columns):
    return sorted(int(k[3:-3]) for k in columns
                  if k.startswith("tau") and k.endswith("_nm"))


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def break_wraps(t, y, *others):
    """t, y and others with a NaN inserted wherever y jumps by more than π.

    Wrapped angles jump by 2π when they cross the branch cut; without the
    break the line draws a vertical stroke across the plot there.
    """
    jumps = np.flatnonzero(np.abs(np.diff(y)) > np.pi) + 1
    return tuple(np.insert(np.asarray(a, dtype=float), jumps, np.nan)
                 for a in (t, y) + others)


def experiment_name(summary):
    return summary.get("experiment") or summary.get("name") or "experiment"


def title_of(summary):
    observer = summary.get("observer")
    if observer is None:
        observer = summary.get("controller", {}).get("disturbance_observer")
    return experiment_name(summary) + (" (disturbance observer)" if observer else "")


def run_label(summary):
    """The paper's name for a task run: default costs or velocity cost ×k."""
    controller = summary.get("controller", {})
    everywhere = controller.get("velocity_weight")
    outside = controller.get("velocity_weight_outside_limits")
    if everywhere is None and outside is None:
        return title_of(summary)
    if everywhere not in (None, 1):
        label = "velocity cost ×%g" % everywhere
    elif outside not in (None, 1):
        label = "velocity cost ×%g outside the limits" % outside
    else:
        label = "default costs"
    return label + (" (observer)" if summary.get("observer") else "")


def format_sigma(v):
    if v >= 1e3 or v < 1e-3:
        mantissa, exponent = ("%.0e" % v).split("e")
        return "%se%d" % (mantissa, int(exponent))
    return "%g" % v


def region_noise(summary):
    """{region begin [s]: GP noise std} from summary "gp_noise_std".

    Its keys name the time span, e.g. "[0,2) s".
    """
    noise = summary.get("gp_noise_std")
    if not isinstance(noise, dict):
        return {}
    out = {}
    for span, value in noise.items():
        m = re.match(r"\s*[\[(]\s*([-+0-9.eE]+)\s*,", span)
        if m:
            out[float(m.group(1))] = value
    return out


def regions(summary):
    """[(begin, end, label)] of the regions that split the run (not low_steady,
    which is a sub-span of low)."""
    noise = region_noise(summary)
    out = []
    for r in summary.get("regions", []):
        if r.get("name") == "low_steady":
            continue
        label = r.get("name", "")
        sigma = noise.get(float(r["begin_s"]))
        if sigma is not None:
            label += ", σn = " + format_sigma(sigma)
        out.append((r["begin_s"], r.get("end_s", r["begin_s"]), label))
    return out


def draw_regions(ax, summary, labels=True):
    """Region boundaries as vertical lines, each region's name and noise
    written at the top of its span."""
    top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
    for begin, end, label in regions(summary):
        if begin > 0:
            ax.axvline(begin, color="0.3", lw=0.8, ls=":")
        if labels:
            ax.text(0.5 * (begin + end), 0.97, label, transform=top, ha="center", va="top",
                    fontsize=7.5, bbox=dict(facecolor="white", edgecolor="0.7", lw=0.5, pad=1.5))


def shade_beyond(ax, value, side, horizontal, label=None):
    """The limit line at value and its forbidden side (side "max": values
    above are forbidden), hatched up to the plot's edge. horizontal: the
    limit is on the plot's y axis. Call after the data is drawn: the
    span reaches the current view limits and keeps them, widened only to
    keep the line in view."""
    get, put = (ax.get_ylim, ax.set_ylim) if horizontal else (ax.get_xlim, ax.set_xlim)
    lo, hi = get()
    margin = 0.05 * (hi - lo)
    lo, hi = min(lo, value - margin), max(hi, value + margin)
    span = (value, hi) if side == "max" else (lo, value)
    if horizontal:
        ax.axhspan(*span, **FORBIDDEN)
        ax.axhline(value, label=label, **LIMIT_LINE)
    else:
        ax.axvspan(*span, **FORBIDDEN)
        ax.axvline(value, label=label, **LIMIT_LINE)
    put(lo, hi)


def limit_text(lim, unit):
    return "%s %s %g %s" % (lim.get("name", "").split("_")[0],
                            "≤" if lim.get("side", "max") == "max" else "≥", lim["value"], unit)


def limits_of(summary, target, index=None):
    return [lim for lim in summary.get("limits", [])
            if lim.get("target") == target and (index is None or lim.get("index") == index)]


def joint_tracking(summary, c, path):
    names = outputs(c)
    t = c["t_s"]
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(9, 2.8 * (len(names) + 1)), sharex=True)
    for ax, name in zip(axes, names):
        mean, std = c["gp_mean_" + name], c["gp_std_" + name]
        # The achieved angle drawn on the branch nearest the reference
        # (errors are wrapped), broken where it crosses ±π about it.
        y = c["ref_" + name] + wrap(c["y_" + name] - c["ref_" + name])
        tm, m, lo_band, hi_band = break_wraps(t, mean, mean - 2 * std, mean + 2 * std)
        ax.fill_between(tm, lo_band, hi_band, color="tab:blue", alpha=0.15, lw=0, label="GP mean ± 2σ")
        ax.plot(tm, m, color="tab:blue", lw=1, label="GP mean")
        ax.plot(t, c["ref_" + name], "k--", lw=0.8, label="reference")
        ax.plot(*break_wraps(t, y), color="tab:red", lw=1.2, label="achieved (wrapped to the reference)")
        lo = min(c["ref_" + name].min(), y.min()) - 0.5
        hi = max(c["ref_" + name].max(), y.max()) + 0.5
        ax.set_ylim(lo, hi)
        ax.set_ylabel(name + " [rad]")
        draw_regions(ax, summary)
        for lim in limits_of(summary, "joint", names.index(name)):
            shade_beyond(ax, lim["value"], lim.get("side", "max"), True, limit_text(lim, "rad"))
    # Below the panel: the region labels take its top.
    axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), fontsize=7, ncol=4, frameon=False)
    # The paper's figure of merit, or, for a skill without regions, the whole run's.
    rmse = summary.get("rmse_rad", {})
    region = "low_steady" if "low_steady" in rmse else "all"
    axes[0].set_title("%s: %s RMSE %s" % (
        title_of(summary), region if region == "low_steady" else "whole-run",
        ", ".join("%s %.4f rad" % (k, v) for k, v in rmse.get(region, {}).items() if v is not None)), fontsize=10)
    ax = axes[-1]
    for j in joints(c):
        ax.plot(t, c["tau%d_nm" % j], lw=1, label="τ%d" % j)
    draw_regions(ax, summary, labels=False)
    controller = summary.get("controller", {})
    # The free swing ends at 2 s in the paper's joint experiment only.
    if "horizon" in controller and "period_s" in controller and "free_swing_max_abs_tau" in summary:
        ax.axvline(2.0 - controller["horizon"] * controller["period_s"], color="gray", lw=0.6,
                   ls="--", label="horizon reaches 2 s")
    entry = summary.get("region_entry", {})
    if "entry_s" in entry:
        # Fig. 1's claim: maximum torque as the low-variance region enters the horizon.
        ax.axvline(entry["entry_s"], color="tab:red", lw=0.8, ls="--",
                   label="horizon reaches the low region (%.2f s)" % entry["entry_s"])
        if entry.get("first_max_torque_s") is not None:
            ax.axvline(entry["first_max_torque_s"], color="tab:red", lw=0.6, ls=":",
                       label="first |τ| at the limit (%.2f s)" % entry["first_max_torque_s"])
    ax.set_ylabel("torque [N·m]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def output_limits(ax, summary, horizontal_index=0, labelled=True):
    """Task-space limits in a path plot: a limit on output horizontal_index is
    vertical, one on the other output horizontal."""
    for lim in limits_of(summary, "output"):
        shade_beyond(ax, lim["value"], lim.get("side", "max"), lim["index"] != horizontal_index,
                     limit_text(lim, "m") if labelled else None)


def path_axes(ax, summary, names):
    """Reach circle, base, equal axes and the task limits of a y–z plot."""
    reach = summary.get("reachability", {}).get("reach_m")
    if reach:
        a = np.linspace(0, 2 * np.pi, 200)
        ax.plot(reach * np.cos(a), reach * np.sin(a), color="gray", lw=0.6, ls=":", label="reach")
    ax.plot([0], [0], "ko", ms=4)
    ax.set_aspect("equal")
    ax.set_xlim(-0.1, 1.15)
    ax.set_ylim(-0.1, 1.15)
    output_limits(ax, summary)
    ax.set_xlabel(names[0] + " [m]")
    ax.set_ylabel(names[1] + " [m]")


def zoom_to_paths(ax, *paths):
    """Equal-aspect view of the paths (each [y, z]) with a margin, the limit
    spans kept to the view's edges."""
    ys = np.concatenate([p[0] for p in paths])
    zs = np.concatenate([p[1] for p in paths])
    margin = 0.15 * max(np.ptp(ys), np.ptp(zs))
    ax.set_xlim(ys.min() - margin, ys.max() + margin)
    ax.set_ylim(zs.min() - margin, zs.max() + margin)


def draw_path(ax, summary, c, label_run="achieved"):
    names = outputs(c)
    ax.plot(c["ref_" + names[0]], c["ref_" + names[1]], "k--", lw=0.8, label="reference")
    ax.plot(c["gp_mean_" + names[0]], c["gp_mean_" + names[1]], color="tab:blue", lw=0.8, label="GP mean")
    ax.plot(c["y_" + names[0]], c["y_" + names[1]], color="tab:red", lw=1.4, label=label_run)
    path_axes(ax, summary, names)


def violations_text(summary):
    v = summary.get("max_violation", {})
    return ", ".join("%s %.2g" % (k, x) for k, x in v.items())


def task_plots(summary, c, directory):
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_path(ax, summary, c)
    ax.legend(loc="lower left", fontsize=7)
    rmse_pos = summary.get("rmse_pos_m", {}).get("norm", np.nan)
    rmse_vel = summary.get("rmse_vel_mps", {}).get("norm", np.nan)
    ax.set_title("\n".join([title_of(summary)] + textwrap.wrap(
        "RMSE pos %.4f m, vel %.4f m/s; max violation %s" % (rmse_pos, rmse_vel, violations_text(summary)),
        80)), fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "task_path.png"), dpi=110)
    plt.close(fig)

    names = outputs(c)
    t = c["t_s"]
    js = joints(c)
    # Outputs, their rates, the joint angles (with the joint limits), torques.
    fig, axes = plt.subplots(len(names) * 2 + 2, 1, figsize=(9, 13), sharex=True)
    for i, name in enumerate(names):
        ax = axes[i]
        ax.plot(t, c["ref_" + name], "k--", lw=0.8, label="reference")
        ax.plot(t, c["gp_mean_" + name], color="tab:blue", lw=0.8, label="GP mean")
        ax.plot(t, c["y_" + name], color="tab:red", lw=1.2, label="achieved")
        for lim in limits_of(summary, "output", i):
            shade_beyond(ax, lim["value"], lim.get("side", "max"), True, limit_text(lim, "m"))
        ax.set_ylabel(name + " [m]")
        ax.legend(loc="upper left", fontsize=7, ncol=4)
        ax = axes[len(names) + i]
        ax.plot(t, c["ref_rate_" + name], "k--", lw=0.8, label="reference rate")
        ax.plot(t, c["gp_vel_mean_" + name], color="tab:blue", lw=0.8, label="GP velocity mean")
        ax.plot(t, c["yd_" + name], color="tab:red", lw=1.2, label="achieved")
        ax.set_ylabel("d%s/dt [m/s]" % name)
    axes[len(names)].legend(loc="upper left", fontsize=7, ncol=3)
    ax = axes[-2]
    for j in js:
        ax.plot(*break_wraps(t, c["q%d_rad" % j]), lw=1, label="q%d" % j)
    for lim in limits_of(summary, "joint"):
        shade_beyond(ax, lim["value"], lim.get("side", "max"), True,
                     "q%d %s %g rad" % (lim["index"] + 1, "≤" if lim.get("side") == "max" else "≥",
                                        lim["value"]))
    ax.set_ylabel("joint angle [rad]")
    ax.legend(loc="upper left", fontsize=7, ncol=3)
    ax = axes[-1]
    for j in js:
        ax.plot(t, c["tau%d_nm" % j], lw=1, label="τ%d" % j)
    relaxed = c["relaxed"] > 0 if "relaxed" in c else np.zeros(len(t), bool)
    if relaxed.any():
        ax.plot(t[relaxed], np.zeros(relaxed.sum()), "k|", ms=6, label="relaxed step")
    ax.set_ylabel("torque [N·m]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper left", fontsize=7, ncol=3)
    axes[0].set_title(title_of(summary))
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "task_tracking.png"), dpi=110)
    plt.close(fig)


def compare_task(runs, out):
    """The paper's Fig. 2: both runs' paths against the reference, the
    limits, and the velocity profiles."""
    (sa, ca) = runs[0]
    names = outputs(ca)
    fig = plt.figure(figsize=(15, 6.5))
    grid = fig.add_gridspec(3, 2, width_ratios=[1, 1.25])
    ax = fig.add_subplot(grid[:, 0])
    ax.plot(ca["ref_" + names[0]], ca["ref_" + names[1]], "k--", lw=0.9, label="reference")
    labels = [run_label(s) for s, _ in runs]
    for (s, c), label, colour in zip(runs, labels, RUN_COLOURS):
        ax.plot(c["y_" + names[0]], c["y_" + names[1]], color=colour, lw=1.4,
                label="%s: RMSE pos %.4f m, vel %.4f m/s" % (
                    label, s.get("rmse_pos_m", {}).get("norm", np.nan),
                    s.get("rmse_vel_mps", {}).get("norm", np.nan)))
    path_axes(ax, sa, names)
    zoom_to_paths(ax, [ca["ref_" + n] for n in names], *[[c["y_" + n] for n in names] for _, c in runs])
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, ncol=2, frameon=False)
    ax.set_title("%s: tool path (forbidden side of each limit hatched)" % experiment_name(sa), fontsize=10)

    rate_axes = [fig.add_subplot(grid[0, 1])]
    rate_axes += [fig.add_subplot(grid[i, 1], sharex=rate_axes[0]) for i in (1, 2)]
    for i, name in enumerate(names):
        r = rate_axes[i]
        r.plot(ca["t_s"], ca["ref_rate_" + name], "k--", lw=0.9, label="reference")
        for (s, c), label, colour in zip(runs, labels, RUN_COLOURS):
            r.plot(c["t_s"], c["yd_" + name], color=colour, lw=1.1, label=label)
        r.set_ylabel("d%s/dt [m/s]" % name)
    r = rate_axes[2]
    r.plot(ca["t_s"], np.hypot(ca["ref_rate_" + names[0]], ca["ref_rate_" + names[1]]), "k--",
           lw=0.9, label="reference")
    for (s, c), label, colour in zip(runs, labels, RUN_COLOURS):
        r.plot(c["t_s"], np.hypot(c["yd_" + names[0]], c["yd_" + names[1]]), color=colour, lw=1.1,
               label=label)
    r.set_ylabel("tip speed [m/s]")
    r.set_xlabel("t [s]")
    for r in rate_axes[:2]:
        r.tick_params(labelbottom=False)
    rate_axes[0].legend(loc="upper right", fontsize=7.5, ncol=3)
    rate_axes[0].set_title("velocity profiles", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def compare_joint(runs, out):
    (sa, ca) = runs[0]
    names = outputs(ca)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(9, 8.5), sharex=True)
    for i, name in enumerate(names):
        ax = axes[i]
        ax.plot(ca["t_s"], ca["ref_" + name], "k--", lw=0.8, label="reference")
        for s, c in runs:
            y = c["ref_" + name] + wrap(c["y_" + name] - c["ref_" + name])
            ax.plot(*break_wraps(c["t_s"], y), lw=1.1, label=title_of(s))
        ax.set_ylabel(name + " [rad]")
        draw_regions(ax, sa, labels=(i == 0))
    axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), fontsize=7, ncol=3, frameon=False)
    for s, c in runs:
        total = sum(np.abs(c["tau%d_nm" % j]) for j in joints(c))
        axes[-1].plot(c["t_s"], total, lw=1, label=title_of(s))
    draw_regions(axes[-1], sa, labels=False)
    axes[-1].set_ylabel(" + ".join("|τ%d|" % j for j in joints(ca)) + " [N·m]")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("%s against %s" % (title_of(runs[0][0]), title_of(runs[1][0])), fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def compare(a, b, out):
    runs = [load(a), load(b)]
    if "rmse_pos_m" in runs[0][0] or "y_y" in runs[0][1]:
        compare_task(runs, out)
    else:
        compare_joint(runs, out)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", nargs="?")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"))
    p.add_argument("--out")
    a = p.parse_args()
    if a.compare:
        if not a.out:
            p.error("--compare needs --out")
        compare(a.compare[0], a.compare[1], a.out)
        return 0
    if not a.dir:
        p.error("give a run folder or --compare A B --out PNG")
    summary, c = load(a.dir)
    if "rmse_rad" in summary or "regions" in summary:
        joint_tracking(summary, c, os.path.join(a.dir, "joint_tracking.png"))
    else:
        task_plots(summary, c, a.dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
