"""Harder percepts for `cmdash eval localization`: false lines added and blind stretches, to show that
neither makes the filter diverge (issue 16). Applied to the percepts of the vision (or the truth), the
same for every filter of the evaluation, reproducible from a seed.

- false lines: per frame a Poisson number (mean `false_lines`) of segments that are not on the field,
  robot frame: their middle uniform in the camera's usual footprint (200-2500 mm ahead, within
  +-45 degrees), 150-800 mm long, any direction (what a white robot leg, a shadow edge or a sticker
  looks like to the line stage);
- blind stretches: 1 s stretches in which every percept is dropped (a robot or a hand in front of the
  camera), placed at random until they cover the share `blind` of the run's frames.
"""

from __future__ import annotations

import numpy as np

BLIND_STRETCH_S = 1.0


def false_line_rows(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 4) robot-frame segments [x1, y1, x2, y2] (mm) that are not field lines."""
    r = rng.uniform(200.0, 2500.0, n)
    b = rng.uniform(-np.pi / 4, np.pi / 4, n)
    half = rng.uniform(75.0, 400.0, n)
    d = rng.uniform(-np.pi, np.pi, n)
    cx, cy = r * np.cos(b), r * np.sin(b)
    dx, dy = half * np.cos(d), half * np.sin(d)
    return np.c_[cx - dx, cy - dy, cx + dx, cy + dy]


def blind_frames(t: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """Frames (bool mask) in 1 s stretches covering about `share` of the frames."""
    mask = np.zeros(len(t), bool)
    if share <= 0 or len(t) == 0:
        return mask
    for _ in range(10 * len(t)):
        if mask.mean() >= share:
            break
        t0 = rng.uniform(t[0], max(t[0], t[-1] - BLIND_STRETCH_S))
        mask |= (t >= t0) & (t < t0 + BLIND_STRETCH_S)
    return mask


def perturb(percepts: list[dict], t: np.ndarray, false_lines: float = 0.0, blind: float = 0.0,
            seed: int = 0) -> tuple[list[dict], dict]:
    """The percepts with false lines added and blind stretches dropped; and what was done."""
    rng = np.random.default_rng(seed)
    dark = blind_frames(np.asarray(t, float), blind, rng)
    out, added = [], 0
    for i, p in enumerate(percepts):
        if dark[i]:
            out.append(None)
            continue
        k = int(rng.poisson(false_lines)) if false_lines > 0 else 0
        if k:
            q = dict(p)
            q["lines"] = np.ascontiguousarray(np.vstack([p["lines"], false_line_rows(rng, k)]))
            added += k
            out.append(q)
        else:
            out.append(p)
    return out, {"false_lines_per_frame": false_lines, "false_lines_added": added, "blind_share": blind,
                 "blind_frames": int(dark.sum()), "seed": seed}
