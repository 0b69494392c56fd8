"""COCO-17 skeleton graph and seed 000's partition strategies (Eq 8-11), D = 1.

A partition strategy turns the 1-hop neighbourhood ``B(v_i)`` of every root joint ``i``
(the root itself plus its bone neighbours) into ``K`` labelled subsets. The result is a
stack of adjacency matrices ``A[k, i, j] = 1`` when neighbour ``j`` of root ``i`` gets label
``k``; the graph convolution (Eq 5) aggregates ``out[i] = sum_k sum_j A[k, i, j] x[j] W_k``.

Strategies live in :data:`PARTITIONS`, keyed by name; add one with :func:`register_partition`.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from agribot.core.skeleton import ARM_JOINTS, EDGES, NUM_JOINTS

#: (root, neighbour) -> subset label; returns None when j is not in B(i).
LabelFn = Callable[[int, int], int]


def neighbour_sets() -> list[list[int]]:
    """``B(v_i)`` for D = 1: each joint itself followed by its bone neighbours (sorted)."""
    nbrs: list[set[int]] = [set() for _ in range(NUM_JOINTS)]
    for a, b in EDGES:
        nbrs[int(a)].add(int(b))
        nbrs[int(b)].add(int(a))
    return [[i, *sorted(nbrs[i])] for i in range(NUM_JOINTS)]


@lru_cache(maxsize=1)
def rest_pose_centre_distances() -> np.ndarray:
    """Distance [m] of every joint from the skeleton's centre of gravity in a rest pose.

    The centre of gravity is the mean of all 17 joints (seed 000 §II-D 1), evaluated on the
    simulator's average 1.70 m standing body. Shape: (17,).
    """
    from agribot.core.body import STANDING, Body, BodyDims

    joints = Body(BodyDims.from_height(1.70)).joints(STANDING)
    return np.linalg.norm(joints - joints.mean(axis=0), axis=1)


#: Distances closer than this count as equal in Eq 8 (left/right twins) [m].
EQUAL_DISTANCE_TOL = 1e-3


def _spatial(i: int, j: int) -> int:
    """Eq 8: 0 root or equally far (r_j = r_i), 1 centrifugal (r_j < r_i), 2 centripetal.

    Here ``r_j`` is the root's distance to the centre of gravity, ``r_i`` the neighbour's.
    """
    r = rest_pose_centre_distances()
    if i == j or abs(r[i] - r[j]) < EQUAL_DISTANCE_TOL:
        return 0
    return 1 if r[i] < r[j] else 2


def _distance(i: int, j: int) -> int:
    """Eq 9: the hop distance, 0 for the root and 1 for its neighbours."""
    return 0 if i == j else 1


def _arm_body(i: int, j: int) -> int:
    """Eq 10: 0 when the neighbour is an arm joint, 1 when it belongs to the body."""
    return 0 if j in ARM_JOINTS else 1


def _arm_body_distance(i: int, j: int) -> int:
    """Eq 11: 0 root & arm, 1 root & body, 2 non-root & arm, 3 non-root & body."""
    return (0 if i == j else 2) + (0 if j in ARM_JOINTS else 1)


#: name -> (number of subsets K, label function l(v_i, v_j)).
PARTITIONS: dict[str, tuple[int, LabelFn]] = {}


def register_partition(name: str, num_subsets: int, label: LabelFn) -> None:
    """Add a partition strategy to the registry under ``name``."""
    if name in PARTITIONS:
        raise ValueError(f"partition strategy {name!r} is already registered")
    PARTITIONS[name] = (num_subsets, label)


register_partition("spatial", 3, _spatial)
register_partition("distance", 2, _distance)
register_partition("arm_body", 2, _arm_body)
register_partition("arm_body_distance", 4, _arm_body_distance)

#: Human-readable names for tables, in seed 000 Table I's row order.
PARTITION_TITLES: dict[str, str] = {
    "spatial": "Spatial configuration",
    "distance": "Distance",
    "arm_body": "Arm-Body",
    "arm_body_distance": "Arm-Body & Distance",
}


def partition_labels(name: str) -> np.ndarray:
    """Label ``l(v_i, v_j)`` for every pair: -1 outside ``B(v_i)``. Shape: (V, V), int."""
    if name not in PARTITIONS:
        raise KeyError(f"unknown partition strategy {name!r}; known: {sorted(PARTITIONS)}")
    _, label = PARTITIONS[name]
    out = np.full((NUM_JOINTS, NUM_JOINTS), -1, dtype=np.int64)
    for i, nbrs in enumerate(neighbour_sets()):
        for j in nbrs:
            out[i, j] = label(i, j)
    return out


def adjacency_stack(name: str, normalise: bool = True) -> np.ndarray:
    """The partitioned adjacency of strategy ``name``. Shape: (K, V, V), float32.

    ``A[k, i, j]`` is 1 (or ``1 / Z_i(j)`` with ``normalise``) when joint ``j`` is in root
    ``i``'s neighbourhood with label ``k``. ``Z_i(j)`` is the cardinality of the subset that
    ``j`` falls in (seed 000 Eq 5), so each non-empty row of every ``A[k]`` sums to 1.
    Subsets that are empty for every root are kept, so ``K`` is the strategy's own.
    """
    labels = partition_labels(name)
    k_subsets = PARTITIONS[name][0]
    stack = np.zeros((k_subsets, NUM_JOINTS, NUM_JOINTS), dtype=np.float32)
    rows, cols = np.nonzero(labels >= 0)
    stack[labels[rows, cols], rows, cols] = 1.0
    if normalise:
        z = stack.sum(axis=2, keepdims=True)
        stack = np.divide(stack, z, out=np.zeros_like(stack), where=z > 0)
    return stack
