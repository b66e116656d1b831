#!/usr/bin/env python3
"""Writes the synthetic maps of missions/paper-*.yaml and missions/trap-30x30.yaml.

The paper's Figures 5 and 10 are lost, so these maps are designed in their spirit: obstacles on about a
quarter of the cells (blocks of 1-4 cells a side, like the paper's grid maps), start at the top-left,
goal at the bottom-right, and a height field of a few smooth hills. trap-30x30 adds a large concave
obstacle that faces the start, so that goal-greedy heuristics walk into it.

Deterministic (fixed seeds); run from the repo root: python3 terrain/tools/make_paper_maps.py
"""
import math
import random
from collections import deque
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent
BASE_M = 400.0  # ground level near the origin (Zurich), metres AMSL


def hills(n, seed, count, amp):
    rnd = random.Random(seed)
    peaks = [(rnd.uniform(0, n), rnd.uniform(0, n), rnd.uniform(0.4, 1.0) * amp, rnd.uniform(n / 8, n / 4))
             for _ in range(count)]
    return [[BASE_M + sum(h * math.exp(-((r - pr) ** 2 + (c - pc) ** 2) / (2 * s * s)) for pr, pc, h, s in peaks)
             for c in range(n)] for r in range(n)]


def reachable(grid, start, goal):
    n = len(grid)
    seen = {start}
    q = deque([start])
    while q:
        r, c = q.popleft()
        if (r, c) == goal:
            return True
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if not (0 <= rr < n and 0 <= cc < n) or grid[rr][cc] or (rr, cc) in seen:
                    continue
                if dr and dc and (grid[r][cc] or grid[rr][c]):
                    continue  # no corner cutting (Step 4)
                seen.add((rr, cc))
                q.append((rr, cc))
    return False


def blocks(n, seed, share, keep_free, base=None):
    rnd = random.Random(seed)
    grid = [row[:] for row in base] if base else [[0] * n for _ in range(n)]
    target = int(round(share * n * n))
    while sum(map(sum, grid)) < target:
        h, w = rnd.randint(1, max(1, n // 8)), rnd.randint(1, max(1, n // 8))
        r0, c0 = rnd.randrange(n - h + 1), rnd.randrange(n - w + 1)
        cells = [(r, c) for r in range(r0, r0 + h) for c in range(c0, c0 + w)]
        if any(cell in keep_free for cell in cells):
            continue
        trial = [row[:] for row in grid]
        for r, c in cells:
            trial[r][c] = 1
        if reachable(trial, (0, 0), (n - 1, n - 1)):
            grid = trial
    return grid


def corner_zone(n, k=2):
    return {(r, c) for r in range(k) for c in range(k)} | {(n - 1 - r, n - 1 - c) for r in range(k) for c in range(k)}


def write(name, heights, obstacles, lat, lon, note):
    n = len(heights)
    (OUT / f"{name}.heights.csv").write_text("".join(",".join(f"{h:.1f}" for h in row) + "\n" for row in heights))
    (OUT / f"{name}.obstacles.csv").write_text("".join(",".join(str(v) for v in row) + "\n" for row in obstacles))
    share = sum(map(sum, obstacles)) / (n * n)
    (OUT / f"{name}.yaml").write_text(
        f"# {note}\n# {n}x{n} cells, {share:.1%} obstacles. Made by terrain/tools/make_paper_maps.py.\n"
        f"name: {name}\n"
        f"origin: {{lat_deg: {lat}, lon_deg: {lon}}}   # north-west corner of cell (0,0)\n"
        f"cell_size_m: 10.0\n"
        f"heights_csv: {name}.heights.csv\n"
        f"obstacles_csv: {name}.obstacles.csv\n")
    print(name, f"{share:.1%}")


def main():
    n = 10
    write("paper-10x10", hills(n, 10, 3, 30.0), blocks(n, 1010, 0.25, corner_zone(n)), 47.397742, 8.545594,
          "In the spirit of the paper's Figure 5 (lost): a 10x10 grid map over hills.")
    n = 30
    write("paper-30x30", hills(n, 30, 6, 40.0), blocks(n, 3030, 0.25, corner_zone(n, 3)), 47.397742, 8.545594,
          "In the spirit of the paper's Figure 10 (lost): a 30x30 grid map over hills.")
    # The trap: a U-shaped wall opening towards the start, the goal straight behind its bottom.
    trap = [[0] * n for _ in range(n)]
    for i in range(6, 25):
        trap[i][24] = trap[i][25] = 1      # the cup's back wall, between start and goal
        trap[24][i] = trap[25][i] = 1      # its floor, ditto
    for i in range(6, 24):
        trap[6][i] = 1                     # the top arm
        trap[i][6] = 1                     # the left arm
    for i in range(7, 14):
        trap[6][i] = 0                     # the mouth faces the start (top-left)
        trap[i][6] = 0
    free = corner_zone(n, 3) | {(r, c) for r in range(7, 24) for c in range(7, 24)}
    write("trap-30x30", hills(n, 31, 5, 40.0), blocks(n, 3131, 0.25, free, base=trap), 47.397742, 8.545594,
          "A trap: a large concave obstacle whose mouth faces the start; goal-greedy ants walk into it.")


if __name__ == "__main__":
    main()
