"""The points of a study: grid x list x random sample x seeds, in a fixed order.

The order is the product's, the runs outermost, then the grid's axes in file
order, the list, the sample, and the seeds innermost, so a point's index names the same run whatever executes it. The
random sample is drawn once, before any run, from numpy's PCG64 seeded with
`random.seed`: sample k draws its parameters in file order, so the same file
gives the same sample on any machine with the same numpy.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from softarm.sweep.study import RandomParameter, Study, _scaled

__all__ = ["Point", "count", "draw", "expand"]


@dataclass
class Point:
    index: int
    run: str                                  # the scenario run
    overrides: Dict[str, Any]                 # everything given to override_run (fixed + varied + seed)
    parameters: Dict[str, Any]                # the varied paths and their values
    scales: Dict[str, Any] = field(default_factory=dict)  # the factors of scaled parameters
    seed: Optional[int] = None                # the study's seed for this run (None: the scenario's)


def count(study: Study) -> int:
    n = len(study.runs) * math.prod(len(a.values) for a in study.grid)
    return n * max(1, len(study.points)) * (study.samples if study.random else 1) * len(study.seeds or [None])


def draw(parameters: List[RandomParameter], samples: int, seed: int) -> List[Dict[str, Any]]:
    """`samples` draws: per sample {path: (value, factor or None)}."""
    rng = np.random.Generator(np.random.PCG64(seed))
    out = []
    for _ in range(samples):
        sample = {}
        for p in parameters:
            size = p.size
            a, b = np.asarray(p.a, float), np.asarray(p.b, float)
            if p.distribution == "uniform":
                x = rng.uniform(a, b, size)
            elif p.distribution == "normal":
                x = rng.normal(a, b, size)
            else:
                x = np.exp(rng.uniform(np.log(a), np.log(b), size))
            x = x.tolist() if size is not None else float(x)
            # scale: the draw is the factor, the value base x factor (entry by entry)
            sample[p.path] = (_scaled(p.base, x, p.path, "random"), x) if p.scale else (x, None)
        out.append(sample)
    return out


def expand(study: Study, limit: Optional[int] = None) -> List[Point]:
    """The study's points in order (the first `limit` of them)."""
    grid = [[(a.path, v, a.scales[k] if a.scales is not None else None) for k, v in enumerate(a.values)]
            for a in study.grid]
    listed = [[(p, v, None) for p, v in point.items()] for point in study.points] or [[]]
    sampled = ([[(p, v, f) for p, (v, f) in s.items()] for s in draw(study.random, study.samples, study.random_seed)]
               if study.random else [[]])
    seeds = study.seeds or [None]
    points: List[Point] = []
    for combo in itertools.product(study.runs, *grid, listed, sampled, seeds):
        run, *axes, point, sample, seed = combo
        chosen = list(axes) + list(point) + list(sample)
        parameters = {path: v for path, v, _ in chosen}
        scales = {path: f for path, v, f in chosen if f is not None}
        overrides = {**study.overrides, **parameters}
        if seed is not None:
            overrides["seed"] = seed
        points.append(Point(len(points), run, overrides, parameters, scales, seed))
        if limit is not None and len(points) >= limit:
            break
    return points
