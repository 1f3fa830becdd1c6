#!/usr/bin/env python3
"""Writes the example demonstrations of docs/demonstrations.md.

reach-demos.csv  four joint-space demonstrations of the planar arm (q1, q2 in
                 rad): a minimum-jerk reach from about (0.3, 0.5) rad to about
                 (1.2, -0.4) rad, 3.0 to 4.2 s long, each with its own smooth
                 deviation from the common path and 1 mrad of sensor noise.
trace-demos.csv  three 2-D task-space demonstrations (mm) of an arc drawn on
                 the planar arm's y-z plane, 3.2 to 4.0 s long; trace.toml puts
                 the drawing's origin at y = 0.55 m, z = 0.35 m.

Sampled at 50 Hz; a fixed seed, so that running it again writes the same
bytes (tests/setup checks that). Usage: make_example_demos.py [OUT_DIR]
(default: this script's folder).
"""
import os
import sys

import numpy as np

RATE_HZ = 50.0


def minimum_jerk(s):
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def bump(s):
    # Zero at both ends with zero slope: a deviation that keeps the ends at rest.
    return np.sin(np.pi * s) ** 2


def times(duration_s):
    n = int(round(duration_s * RATE_HZ))
    return np.arange(n + 1) / RATE_HZ


def write(path, header, rows):
    with open(path, "w", encoding="ascii", newline="\n") as out:
        out.write(header)
        for row in rows:
            out.write(",".join(row) + "\n")


def reach_demos(rng):
    start = np.array([0.3, 0.5])
    goal = np.array([1.2, -0.4])
    rows = []
    for demo, duration in enumerate([3.0, 3.4, 3.8, 4.2]):
        t = times(duration)
        s = t / duration
        offset_start = rng.normal(0.0, 0.01, 2)
        offset_goal = rng.normal(0.0, 0.01, 2)
        deviation = rng.normal(0.0, 0.06, 2)
        for k, tk in enumerate(t):
            a = start + offset_start
            b = goal + offset_goal
            q = a + minimum_jerk(s[k]) * (b - a) + deviation * bump(s[k]) + rng.normal(0.0, 0.001, 2)
            rows.append([str(demo), "%.2f" % tk, "%.5f" % q[0], "%.5f" % q[1]])
    header = (
        "# Joint-space demonstrations of the planar arm (docs/demonstrations.md):\n"
        "# q1, q2 in rad, 50 Hz. Written by make_example_demos.py; do not edit.\n"
        "demo,time_s,q1,q2\n"
    )
    return header, rows


def trace_demos(rng):
    rows = []
    for demo, duration in enumerate([3.2, 3.6, 4.0]):
        t = times(duration)
        s = t / duration
        radius_x = 150.0 + rng.normal(0.0, 4.0)
        radius_y = 100.0 + rng.normal(0.0, 4.0)
        wobble = rng.normal(0.0, 6.0)
        for k, tk in enumerate(t):
            theta = np.pi * (0.3 + 1.4 * minimum_jerk(s[k]))
            x = radius_x * np.cos(theta) + wobble * bump(s[k]) + rng.normal(0.0, 0.3)
            y = radius_y * np.sin(theta) + rng.normal(0.0, 0.3)
            rows.append([str(demo), "%.2f" % tk, "%.2f" % x, "%.2f" % y])
    header = (
        "# 2-D task-space demonstrations, an arc (docs/demonstrations.md):\n"
        "# x, y in mm on the drawing's plane, 50 Hz. Written by make_example_demos.py; do not edit.\n"
        "demo,time_s,x,y\n"
    )
    return header, rows


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    rng = np.random.default_rng(20260101)
    write(os.path.join(out_dir, "reach-demos.csv"), *reach_demos(rng))
    write(os.path.join(out_dir, "trace-demos.csv"), *trace_demos(rng))


if __name__ == "__main__":
    main()
