"""A plain per-cell implementation of SPEC.md, written as directly as the text reads.

It is deliberately naive: Python loops over cells, W as a float updated by the recurrence,
metrics from explicit lists of visit times. It serves as the baseline of the speed benchmark
and as the independent oracle that the tests hold the fast model to.
"""

from __future__ import annotations

import itertools
import math

OFFSETS = [(-1, 0), (1, 0), (0, 1), (0, -1), (-1, 1), (-1, -1), (1, 1), (1, -1)]


class NaivePatrol:
    def __init__(
        self,
        visitable,
        importance,
        c_illegal=-10.0,
        r_min=-0.5,
        r_max=5.0,
        delta=0.055,
        decrement=51,
    ):
        self.visitable = [[bool(v) for v in row] for row in visitable]
        self.importance = [
            [float(v) if self.visitable[r][c] else 0.0 for c, v in enumerate(row)]
            for r, row in enumerate(importance)
        ]
        self.rows, self.cols = len(self.visitable), len(self.visitable[0])
        self.c_illegal, self.r_min, self.r_max = c_illegal, r_min, r_max
        self.delta, self.decrement = delta, decrement

    def reset(self, row, col):
        self.w = [[1.0] * self.cols for _ in range(self.rows)]
        self.r_abs = [list(r) for r in self.importance]
        self.pos = (row, col)
        self.t = 0
        self.visits = {(row, col): [0]}
        self._visit(row, col)

    def _visit(self, row, col):
        self.w[row][col] = 0.0
        self.r_abs[row][col] = max(self.r_abs[row][col] - self.decrement, 0.0)

    def relative(self, row, col):
        return self.w[row][col] * self.r_abs[row][col]

    def step(self, action):
        row, col = self.pos
        tr, tc = row + OFFSETS[action][0], col + OFFSETS[action][1]
        legal = 0 <= tr < self.rows and 0 <= tc < self.cols and self.visitable[tr][tc]
        if legal:
            scale = (self.r_max - self.r_min) / 255.0
            reward = scale * (self.relative(tr, tc) - self.relative(row, col)) + self.r_min
        else:
            reward = self.c_illegal
            tr, tc = row, col
        for r in range(self.rows):
            for c in range(self.cols):
                self.w[r][c] = min(self.w[r][c] + self.delta, 1.0)
        self.t += 1
        self.pos = (tr, tc)
        self.visits.setdefault((tr, tc), []).append(self.t)
        self._visit(tr, tc)
        return reward, legal

    def rgb2(self):
        image = []
        for r in range(self.rows):
            line = []
            for c in range(self.cols):
                if not self.visitable[r][c]:
                    line.append((0, 160, 20))
                elif (r, c) == self.pos:
                    line.append((255, 0, 0))
                else:
                    gray = 255 - round(self.relative(r, c))
                    line.append((gray, gray, gray))
            image.append(line)
        return image


def naive_metrics(visitable, importance, trajectory):
    """The SPEC's metrics from one trajectory [(row, col), ...] of T + 1 cells."""
    cells = [(r, c) for r, row in enumerate(visitable) for c, v in enumerate(row) if v]
    r0 = {cell: float(importance[cell[0]][cell[1]]) for cell in cells}
    top = max(r0.values())
    w = {cell: r0[cell] / top for cell in cells}
    n_steps = len(trajectory) - 1
    times = {cell: [] for cell in cells}
    for t, cell in enumerate(trajectory):
        times[tuple(cell)].append(t)
    coverage = sum(r0[c] for c in cells if times[c]) / sum(r0.values())
    mu = {}
    for c in cells:
        seq = times[c] if times[c] and times[c][0] == 0 else [0, *times[c]]
        gaps = [b - a for a, b in itertools.pairwise(seq)]
        if gaps:
            mu[c] = sum(gaps) / len(gaps)
    t_mean = sum(mu[c] * w[c] for c in mu) / len(mu)
    h_mean = math.sqrt(sum((mu[c] - t_mean * w[c]) ** 2 for c in mu) / len(mu))
    total_idle, worst = 0.0, 0
    for t in range(1, n_steps + 1):
        for c in cells:
            last = max([v for v in times[c] if v <= t], default=0)
            total_idle += w[c] * (t - last)
            if w[c] > 0:
                worst = max(worst, t - last)
    return {
        "coverage": coverage,
        "t_eff": t_mean / coverage,
        "h_eff": h_mean / coverage,
        "avg_idleness": total_idle / (n_steps * len(cells)),
        "worst_idleness": worst,
    }
