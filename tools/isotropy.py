#!/usr/bin/env python3
"""How much the clay's result depends on where the scene sits on the grid (docs/model.md,
"Open problems": the grab turned by 45°).

Runs the behaviour test's grab (a ball of radius 10 in a 48 × 48 × 40 grid, a static grabbing
sphere of radius 4 under it, a grabbing sphere of radius 3 pulled 8 cells out of its side over
40 steps, 60 steps in all) through `vclay run`, once as the test places it and once turned by 45°
about the ball's axis or translated by a fraction of a cell, and prints the symmetric difference
of the two ½ solids as a share of the clay's volume, as tests/test_behaviour.cpp measures it (the
first run's cell centres against the second's density, trilinear, at the same place).

    tools/isotropy.py [--vclay build/release/vclay] [--steps 60] [--params '{"smoothing": 0.1}']
                      [--turn] [--shift DX DY] [--placements]

With neither --turn nor --shift it prints the turned run and three translations. With
--placements it prints the turned difference with the whole scene placed at four sub-cell
offsets on the grid (each run turned about its own axis), and their mean: the figure at one
placement depends on where the scene sits on the grid (docs/model.md, "Open problems").
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import pyopenvdb as vdb

SIZE = (48, 48, 40)
AXIS = (24.0, 24.0)


def scene(turn, shift, steps, params):
    c, s = (math.cos(math.pi / 4), math.sin(math.pi / 4)) if turn else (1.0, 0.0)
    ox, oy = AXIS[0] + shift[0], AXIS[1] + shift[1]

    def at(r, z):
        return [ox + c * r, oy + s * r, z]

    return {
        "grid": {"size": list(SIZE), "cell": 1.0},
        "clay": [{"shape": "sphere", "center": [ox, oy, 20.0], "radius": 10}],
        "tools": [
            {"name": "holder", "shape": "sphere", "radius": 4, "path": [{"step": 0, "pos": [ox, oy, 11.0]}]},
            {"name": "puller", "shape": "sphere", "radius": 3,
             "path": [{"step": 0, "pos": at(9, 20)}, {"step": 40, "pos": at(17, 20)}]},
        ],
        "steps": steps,
        "params": params,
    }


def run(vclay, sc, where, tag):
    path = os.path.join(where, tag + ".json")
    with open(path, "w") as f:
        json.dump(sc, f)
    out = os.path.join(where, tag + ".vdb")
    done = subprocess.run([vclay, "run", path, "--threads", "1", "--save", out], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit("isotropy.py: vclay run failed (exit %d): %s" % (done.returncode, done.stderr.strip() or done.stdout.strip()))
    a = np.zeros(SIZE, np.float32)
    vdb.read(out, "density").copyToArray(a, ijk=(0, 0, 0))
    return a


def trilinear(a, x, y, z):
    x, y, z = x - 0.5, y - 0.5, z - 0.5  # cell centres at i + ½
    i, j, k = np.floor(x).astype(int), np.floor(y).astype(int), np.floor(z).astype(int)
    fx, fy, fz = x - i, y - j, z - k
    out = np.zeros_like(x)
    for di in (0, 1):
        for dj in (0, 1):
            for dk in (0, 1):
                ii, jj, kk = i + di, j + dj, k + dk
                ok = (ii >= 0) & (ii < SIZE[0]) & (jj >= 0) & (jj < SIZE[1]) & (kk >= 0) & (kk < SIZE[2])
                w = (fx if di else 1 - fx) * (fy if dj else 1 - fy) * (fz if dk else 1 - fz)
                v = np.zeros_like(x)
                v[ok] = a[ii[ok], jj[ok], kk[ok]]
                out += w * v
    return out


PLACEMENTS = [(0.0, 0.0), (0.25, 0.1), (0.4, 0.35), (0.1, 0.45)]


def difference(a, b, turn, shift, about=(0.0, 0.0)):
    """The share of a's ½ solid (cell centres) that b, turned (about the axis moved by `about`)
    or moved back, does not share."""
    I, J, K = np.meshgrid(*(np.arange(n) + 0.5 for n in SIZE), indexing="ij")
    ax, ay = AXIS[0] + about[0], AXIS[1] + about[1]
    dx, dy = I - ax, J - ay
    c, s = (math.cos(math.pi / 4), math.sin(math.pi / 4)) if turn else (1.0, 0.0)
    qx, qy = ax + c * dx - s * dy + shift[0], ay + s * dx + c * dy + shift[1]
    ina, inb = a >= 0.5, trilinear(b, qx, qy, K) >= 0.5
    return (ina != inb).sum() / ina.sum()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vclay", default=os.path.join(os.path.dirname(__file__), "..", "build", "release", "vclay"))
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--params", default="{}", help="the scenes' params, JSON")
    ap.add_argument("--turn", action="store_true", help="the second run turned by 45°")
    ap.add_argument("--shift", type=float, nargs=2, metavar=("DX", "DY"), help="the second run moved by (DX, DY, 0) cells")
    ap.add_argument("--placements", action="store_true", help="the turned run at four sub-cell placements of the scene")
    args = ap.parse_args()
    params = json.loads(args.params)
    if args.placements:
        with tempfile.TemporaryDirectory() as where:
            figures = []
            for o in PLACEMENTS:
                a = run(args.vclay, scene(False, o, args.steps, params), where, "base")
                b = run(args.vclay, scene(True, o, args.steps, params), where, "other")
                figures.append(100 * difference(a, b, True, (0.0, 0.0), o))
                print("placed at +(%g, %g): turned by 45°, symmetric difference of the ½ solids %.2f %% of the clay's volume"
                      % (o[0], o[1], figures[-1]), flush=True)
            print("mean %.2f %%, largest %.2f %%" % (np.mean(figures), max(figures)))
        return 0
    cases = []
    if args.turn or args.shift:
        cases.append((args.turn, tuple(args.shift) if args.shift else (0.0, 0.0)))
    else:
        cases = [(True, (0.0, 0.0)), (False, (0.5, 0.5)), (False, (1.0, 0.0)), (False, (1.0, 1.0))]
    with tempfile.TemporaryDirectory() as where:
        base = run(args.vclay, scene(False, (0.0, 0.0), args.steps, params), where, "base")
        for turn, shift in cases:
            other = run(args.vclay, scene(turn, shift, args.steps, params), where, "other")
            what = "turned by 45°" if turn else "moved by (%g, %g, 0) cells" % shift
            print("%-28s symmetric difference of the ½ solids %.2f %% of the clay's volume"
                  % (what, 100 * difference(base, other, turn, shift)), flush=True)


if __name__ == "__main__":
    sys.exit(main())
