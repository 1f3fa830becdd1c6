"""Plots of one LASA shape's runs (written by gpmpc-experiment lasa).

Usage: plot_lasa.py DIR   (DIR holds summary.json, demonstrations.csv and
one CSV per run, <setting>.csv and <setting>-no-observer.csv). Writes

  DIR/path.png   the 2-D path of every setting against the demonstrations
                 and, for the constrained runs, their limit;
  DIR/fig5.png   the paper's Fig. 5: the two constrained runs (default
                 weights, velocity ×100 outside the limit) against the
                 demonstrations, their mean and the limit; also
                 DIR/fig5-no-observer.png from the runs without the observer;
  DIR/gp.png     the GP mean ± 2σ per world axis with the tracked path.

Paths are drawn in the dataset's own plane and units: world points are
projected onto the mapping's axis_x / axis_y about its origin and divided
by its scale (summary.json "mapping"), so the shapes look as in the LASA
dataset, goal at (0, 0).
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

RUNS = [
    ("zero-torque-cost", "R = 0", "tab:blue"),
    ("torque-cost", "R = 0.005", "tab:purple"),
    ("torque-cost-vel10", "R = 0.005, vel ×10", "tab:orange"),
    # The paper's Fig. 5: red the default weights, green the velocity ×100.
    ("constrained-default", "constrained, default weights", "tab:red"),
    ("constrained-vel100", "constrained, vel ×100 outside", "tab:green"),
]
CONSTRAINED = ["constrained-default", "constrained-vel100"]
VARIANTS = [("", "observer on"), ("-no-observer", "no observer")]
FORBIDDEN = dict(facecolor=(1.0, 0.85, 0.85, 0.45), edgecolor=(0.85, 0.2, 0.2, 0.5),
                 hatch="///", linewidth=0, zorder=0)
LIMIT_LINE = dict(color="tab:red", lw=1, ls="--", zorder=1)


def read_csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)


class Plane:
    """World points in the dataset's plane: u along axis_x, v along axis_y,
    about the origin, in dataset units (mm when the summary has no scale)."""

    def __init__(self, summary):
        m = summary.get("mapping", {})
        self.origin = np.array(m.get("origin_m", [0.0, 0.0, 0.0]), dtype=float)
        self.axis_x = np.array(m.get("axis_x", [1.0, 0.0, 0.0]), dtype=float)
        self.axis_y = np.array(m.get("axis_y", [0.0, 1.0, 0.0]), dtype=float)
        scale = m.get("scale_m_per_unit")
        self.scale = scale if scale else 1e-3
        self.unit = ("dataset units, 1 = %g mm on the WAM" % (1e3 * scale)) if scale else "mm"

    def project(self, x, y, z=None):
        p = np.stack([x, y, np.zeros_like(x) if z is None else z], axis=-1) - self.origin
        return p @ self.axis_x / self.scale, p @ self.axis_y / self.scale

    def half_plane(self, axis, value_m):
        """(a, b, c) with world[axis] - value_m = scale·(a u + b v - c)."""
        k = "xyz".index(axis)
        return self.axis_x[k], self.axis_y[k], (value_m - self.origin[k]) / self.scale

    def axis_names(self):
        def world(a):
            i = int(np.argmax(np.abs(a)))
            return ("−" if a[i] < 0 else "+") + "xyz"[i]
        return world(self.axis_x), world(self.axis_y)


def clip_half_plane(box, a, b, c, upper):
    """The part of box (x0, x1, y0, y1) where a x + b y > c (upper) or < c:
    the polygon's vertices, Sutherland–Hodgman against one edge."""
    x0, x1, y0, y1 = box
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    inside = [(a * x + b * y - c) * (1 if upper else -1) >= 0 for x, y in corners]
    out = []
    for i, (p, p_in) in enumerate(zip(corners, inside)):
        q, q_in = corners[(i + 1) % 4], inside[(i + 1) % 4]
        if p_in:
            out.append(p)
        if p_in != q_in:
            fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
            s = fp / (fp - fq)
            out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return out


def draw_limit(ax, plane, constraint, label):
    """The constraint's line in the plane and its forbidden side, hatched
    to the plot's edge; the view is kept."""
    a, b, c = plane.half_plane(constraint["axis"], constraint["value_m"])
    upper = constraint.get("side", "max") == "max"
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    # A box well beyond the view: equal aspect may still widen the view at draw time.
    w, h = x1 - x0, y1 - y0
    polygon = clip_half_plane((x0 - w, x1 + w, y0 - h, y1 + h), a, b, c, upper)
    if polygon:
        ax.add_patch(plt.Polygon(polygon, closed=True, **FORBIDDEN))
    if abs(b) > abs(a):
        u = np.array([x0 - w, x1 + w])
        ax.plot(u, (c - a * u) / b, label=label, **LIMIT_LINE)
    else:
        v = np.array([y0 - h, y1 + h])
        ax.plot((c - b * v) / a, v, label=label, **LIMIT_LINE)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def constraint_text(plane, constraint):
    """The limit in the dataset's units when it is along one dataset axis, and in the world."""
    side = "≤" if constraint.get("side", "max") == "max" else "≥"
    world = "world %s %s %.0f mm" % (constraint["axis"], side, 1e3 * constraint["value_m"])
    a, b, c = plane.half_plane(constraint["axis"], constraint["value_m"])
    for name, along, across in (("x", a, b), ("y", b, a)):
        if abs(across) < 1e-12 and abs(along) > 1e-12:
            # A negative coefficient turns the side around.
            flipped = {"≤": "≥", "≥": "≤"}[side] if along < 0 else side
            return "dataset %s %s %.1f (%s)" % (name, flipped, c / along, world)
    return world


def plane_axes(ax, plane):
    ax.set_aspect("equal", adjustable="datalim")
    wx, wy = plane.axis_names()
    ax.set_xlabel("dataset x (world %s) [%s]" % (wx, plane.unit))
    ax.set_ylabel("dataset y (world %s) [%s]" % (wy, plane.unit))


def draw_demos(ax, plane, demos):
    for i, d in enumerate(np.unique(demos["demo"])):
        rows = demos[demos["demo"] == d]
        ax.plot(*plane.project(rows["x"], rows["y"], rows["z"]), color="0.75", lw=1,
                label="demonstrations" if i == 0 else None)


def draw_mean(ax, plane, run, skill_end):
    inside = run["t_s"] <= skill_end
    u, v = plane.project(run["mean_x"][inside], run["mean_y"][inside], run["mean_z"][inside])
    ax.plot(u, v, "k--", lw=1, zorder=3, label="exemplar mean")
    ax.plot(u[:1], v[:1], "ko", ms=5, mfc="none", label="start")
    ax.plot([0], [0], "k*", ms=10, label="goal")


def tool(plane, run):
    return plane.project(run["x"], run["y"], run["z"])


def legend_below(ax, ncol):
    # Saved with bbox_inches="tight", which keeps it in the picture.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=ncol, frameon=False)


def path_plot(directory, shape, plane, demos, runs, variant, constraint, skill_end):
    fig, ax = plt.subplots(figsize=(7, 7.5))
    draw_demos(ax, plane, demos)
    for key, label, colour in RUNS:
        if key in runs:
            ax.plot(*tool(plane, runs[key]), color=colour, lw=1.4, label=label)
    draw_mean(ax, plane, runs.get("torque-cost", next(iter(runs.values()))), skill_end)
    plane_axes(ax, plane)
    ax.autoscale_view()
    if constraint.get("present") and any(k in runs for k in CONSTRAINED):
        draw_limit(ax, plane, constraint,
                   "limit of the constrained runs,\n%s" % constraint_text(plane, constraint))
    ax.set_title(f"{shape}: tool path on the WAM in the dataset's plane ({variant})")
    legend_below(ax, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "path.png"), dpi=120, bbox_inches="tight")
    plt.close(fig)


def metric_text(summary, key):
    m = summary.get("runs", {}).get(key, {})
    parts = []
    if isinstance(m.get("max_task_violation_m"), (int, float)):
        parts.append("violation %.3f mm" % (1e3 * m["max_task_violation_m"]))
    if isinstance(m.get("goal_error_m"), (int, float)):
        parts.append("goal %.2f mm" % (1e3 * m["goal_error_m"]))
    return " (%s)" % ", ".join(parts) if parts else ""


def fig5_plot(path, shape, summary, plane, demos, runs, suffix, variant, constraint, skill_end):
    """The paper's Fig. 5. Skipped when neither constrained run exists."""
    present = [k for k in CONSTRAINED if k in runs]
    if not present:
        return
    fig, ax = plt.subplots(figsize=(7, 7.5))
    draw_demos(ax, plane, demos)
    draw_mean(ax, plane, runs[present[0]], skill_end)
    for key, label, colour in RUNS:
        if key in present:
            ax.plot(*tool(plane, runs[key]), color=colour, lw=1.6,
                    label=label + metric_text(summary, key + suffix))
    plane_axes(ax, plane)
    ax.autoscale_view()
    if constraint.get("present"):
        draw_limit(ax, plane, constraint,
                   "limit, %s, forbidden side hatched" % constraint_text(plane, constraint))
    ax.set_title(f"{shape}: task-space limit, default weights against velocity ×100 ({variant})",
                 fontsize=10)
    legend_below(ax, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def gp_plot(directory, shape, runs, variant, constraint, skill_end):
    fig, axes = plt.subplots(3, 1, figsize=(8, 9.5), sharex=True)
    base = runs.get("torque-cost", next(iter(runs.values())))
    for i, axis in enumerate("xyz"):
        ax = axes[i]
        t = base["t_s"]
        m, s = base["gp_mean_" + axis], base["gp_std_" + axis]
        ax.fill_between(t, 1e3 * (m - 2 * s), 1e3 * (m + 2 * s), color="0.85", label="GP mean ± 2σ")
        ax.plot(t, 1e3 * m, "k", lw=1, label="GP mean")
        for key, label, colour in RUNS:
            if key in runs:
                ax.plot(runs[key]["t_s"], 1e3 * runs[key][axis], color=colour, lw=1, label=label)
        ax.axvline(skill_end, color="0.5", ls=":", lw=0.8)
        limited = constraint.get("present") and constraint.get("axis") == axis
        if limited and any(k in runs for k in CONSTRAINED):
            v = 1e3 * constraint["value_m"]
            lo, hi = ax.get_ylim()
            lo, hi = min(lo, v), max(hi, v)
            ax.axhspan(*((v, hi) if constraint.get("side", "max") == "max" else (lo, v)), **FORBIDDEN)
            line = ax.axhline(v, label="limit (constrained runs)", **LIMIT_LINE)
            ax.set_ylim(lo, hi)
            if i > 0:
                ax.legend(handles=[line], loc="lower right", fontsize=7)
        ax.set_ylabel(f"world {axis} [mm]")
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"{shape}: GP per world axis and the tracked tool point ({variant})")
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "gp.png"), dpi=110)
    plt.close(fig)


def main(directory):
    with open(os.path.join(directory, "summary.json")) as f:
        summary = json.load(f)
    shape = summary.get("shape", os.path.basename(os.path.normpath(directory)))
    demos = read_csv(os.path.join(directory, "demonstrations.csv"))
    variants = []
    for suffix, variant in VARIANTS:
        runs = {}
        for key, _, _ in RUNS:
            path = os.path.join(directory, key + suffix + ".csv")
            if os.path.exists(path):
                runs[key] = read_csv(path)
        if runs:
            variants.append((suffix, variant, runs))
    if not variants:
        sys.exit("plot_lasa.py: no run CSV in " + directory)
    skill_end = summary.get("demo_duration_s", {}).get("common", np.inf)
    constraint = summary.get("constraint", {})
    plane = Plane(summary)

    # path.png and gp.png from the observer runs when there are any.
    _, variant, runs = variants[0]
    path_plot(directory, shape, plane, demos, runs, variant, constraint, skill_end)
    gp_plot(directory, shape, runs, variant, constraint, skill_end)
    for suffix, variant, runs in variants:
        fig5_plot(os.path.join(directory, "fig5%s.png" % suffix), shape, summary, plane, demos, runs, suffix,
                  variant, constraint, skill_end)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
