"""Branch and bound for a sound lower bound of a function's minimum over a box."""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Mapping

import sympy as sp

from nlverify.interval.boxes import Box, box_ball_map, centre_map, split_widest

__all__ = ["minimize"]


def minimize(domain: Mapping[sp.Symbol, tuple[float, float]], box_lower: Callable, point_value: Callable,
              rel_tol: float, max_boxes: int) -> tuple[float, float, int]:
    """Branch and bound: a sound lower bound of min over the domain, and the best sampled value."""
    variables = tuple(domain)
    root: Box = tuple(domain[x] for x in variables)
    if not variables:
        lower = box_lower({})
        value = point_value({})
        return lower, value, 1
    initial = [root]
    for _ in range(2 * len(variables)):  # start from a grid: fewer pathological first boxes
        initial = [half for box in initial for half in split_widest(box)]
    heap = []
    best = math.inf
    count = 0
    for box in initial:
        lb = box_lower(box_ball_map(box, variables))
        best = min(best, point_value(centre_map(box, variables)))
        heapq.heappush(heap, (lb, count, box))
        count += 1
    while heap and count < max_boxes:
        lb, _, box = heap[0]
        if best - lb <= rel_tol * max(abs(best), 1e-6) + 1e-12:
            break
        heapq.heappop(heap)
        for half in split_widest(box):
            hl = box_lower(box_ball_map(half, variables))
            best = min(best, point_value(centre_map(half, variables)))
            heapq.heappush(heap, (hl, count, half))
            count += 1
    return heap[0][0], best, count
