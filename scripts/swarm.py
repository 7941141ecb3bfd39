#!/usr/bin/env python3
"""Writes a scenario of N robots (N a square): a side x side square start
formation below a chevron of N cells, at the paper's 0.25 m cells, the
square's top row two rows below the chevron's bottom row and its cells on
the chevron's lattice (paper.toml keeps the paper's half-cell offset; these
instances measure the planners, not the shift onto the lattice).

The chevron is `height` rows of `width` cells, each row one cell further
out to the middle row and back (the paper's arrowhead is 4 x 9); of the
factorisations of N, the one whose width/height is closest to the
arrowhead's 4/9 is used.

    python3 scripts/swarm.py 1024 --planner lattice > /tmp/swarm-1024.toml
"""
import argparse
import math
import sys


def chevron_size(n):
    best = None
    for w in range(1, n + 1):
        if n % w:
            continue
        h = n // w
        score = abs(math.log((w / h) / (4 / 9)))
        if best is None or score < best[0]:
            best = (score, w, h)
    return best[1], best[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", type=int, help="number of robots, a square (36, 144, 400, 1024, ...)")
    ap.add_argument("--planner", default="lattice", choices=["lattice", "rows", "direct"])
    ap.add_argument("--estimator", default="ekf", choices=["ekf", "complementary", "odometry"])
    ap.add_argument("--max-time", type=float, default=None, help="s (default: 60 + 2 s per robot)")
    a = ap.parse_args()
    side = math.isqrt(a.robots)
    if side * side != a.robots or side < 1:
        sys.exit(f"error: {a.robots} robots is not a square number")
    w, h = chevron_size(a.robots)
    cell = 0.25
    # The chevron's cells, and its centroid in cells: swarmform centres the
    # shape there, so its lattice sits at -centroid (mod 1 cell).
    cells = [(c + min(r, h - 1 - r), r) for r in range(h) for c in range(w)]
    cx = sum(c for c, _ in cells) / len(cells)
    cy = sum(r for _, r in cells) / len(cells)
    # The square's top row a cell or more below the chevron's bottom row,
    # its cells on the chevron's lattice (no shift onto it needed).
    top = -cy - 2  # two rows below the chevron's bottom row, in cells
    centre_y = top - (side - 1) / 2
    # Snap both onto the lattice: a cell centre of the square is at
    # centre - (side - 1) / 2 + k; the lattice is at -centroid + k.
    def snap(centre, lattice_frac):
        first = centre - (side - 1) / 2
        return centre + (round(first - lattice_frac) - (first - lattice_frac))
    centre_x = snap(0.0, (-cx) % 1)
    centre_y = snap(centre_y, (-cy) % 1)
    gap = -centre_y * cell
    max_time = a.max_time if a.max_time is not None else 60.0 + 2.0 * a.robots
    print(f'''# {a.robots} robots: a {side} x {side} square below a {w} x {h} chevron of
# {a.robots} cells. Written by scripts/swarm.py {a.robots} --planner {a.planner}.
name = "swarm {a.robots}: square to chevron"
seed = 1
dt = 0.02
max_time = {max_time:.1f}

[robot]
model = "turtlebot3-burger"

[start]
cell = {cell}
centroid = [{centre_x * cell:.9f}, {-gap:.9f}]
shape = "rectangle"
width = {side}
height = {side}
heading = 1.5707963267948966

[target]
cell = {cell}
centroid = [0.0, 0.0]
shape = "chevron"
width = {w}
height = {h}

[planner]
kind = "{a.planner}"
row_size = {side}

[sensors]
gps_sigma = 0.05
alpha = 0.7
estimator = "{a.estimator}"

[radio]
local_range = 0.5
loss = 0.0''')


if __name__ == "__main__":
    main()
