"""Partition strategies of seed 000 (Eq 8-11) as (K, V, V) adjacency stacks."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.core.skeleton import EDGES, NUM_JOINTS, Joint
from models.activity.graph import (
    PARTITIONS,
    adjacency_stack,
    partition_labels,
    register_partition,
)

J = Joint


def subset(name: str, root: int) -> list[set[int]]:
    """Neighbours of ``root`` in every subset of strategy ``name``."""
    a = adjacency_stack(name, normalise=False)
    return [set(np.flatnonzero(a[k, root]).tolist()) for k in range(a.shape[0])]


def bones_plus_self() -> np.ndarray:
    a = np.eye(NUM_JOINTS)
    for i, j in EDGES:
        a[i, j] = a[j, i] = 1.0
    return a


@pytest.mark.parametrize(("name", "k"), [("spatial", 3), ("distance", 2), ("arm_body", 2), ("arm_body_distance", 4)])
def test_every_strategy_partitions_the_one_hop_neighbourhood(name: str, k: int) -> None:
    a = adjacency_stack(name, normalise=False)
    assert a.shape == (k, NUM_JOINTS, NUM_JOINTS)
    # Subsets are disjoint and together give exactly B(v_i) with D = 1.
    np.testing.assert_array_equal(a.sum(axis=0), bones_plus_self())


@pytest.mark.parametrize("name", sorted(PARTITIONS))
def test_normalised_rows_sum_to_one_per_non_empty_subset(name: str) -> None:
    a = adjacency_stack(name)
    sums = a.sum(axis=2)
    nonempty = adjacency_stack(name, normalise=False).sum(axis=2) > 0
    np.testing.assert_allclose(sums[nonempty], 1.0, rtol=1e-6)
    assert np.all(sums[~nonempty] == 0)


def test_distance_partition_is_root_then_bones() -> None:
    a = adjacency_stack("distance", normalise=False)
    np.testing.assert_array_equal(a[0], np.eye(NUM_JOINTS))
    assert subset("distance", J.LEFT_ELBOW)[1] == {J.LEFT_SHOULDER, J.LEFT_WRIST}


def test_arm_body_splits_by_the_neighbours_body_part() -> None:
    assert subset("arm_body", J.LEFT_ELBOW) == [
        {J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST},
        set(),
    ]
    assert subset("arm_body", J.LEFT_HIP) == [
        {J.LEFT_SHOULDER},
        {J.LEFT_HIP, J.RIGHT_HIP, J.LEFT_KNEE},
    ]


def test_arm_body_distance_separates_root_and_body_part() -> None:
    # Eq 11: 0 root & arm, 1 root & body, 2 non-root & arm, 3 non-root & body.
    assert subset("arm_body_distance", J.LEFT_SHOULDER) == [
        {J.LEFT_SHOULDER},
        set(),
        {J.RIGHT_SHOULDER, J.LEFT_ELBOW},
        {J.NOSE, J.LEFT_HIP},
    ]
    assert subset("arm_body_distance", J.LEFT_HIP) == [
        set(),
        {J.LEFT_HIP},
        {J.LEFT_SHOULDER},
        {J.RIGHT_HIP, J.LEFT_KNEE},
    ]


def test_spatial_configuration_uses_distance_to_the_centre_of_gravity() -> None:
    # Eq 8 on the rest pose: the knee's hip is nearer the centre (centripetal, 2),
    # its ankle farther (centrifugal, 1); the shoulders' twin counts as equal (0).
    assert subset("spatial", J.LEFT_KNEE) == [{J.LEFT_KNEE}, {J.LEFT_ANKLE}, {J.LEFT_HIP}]
    assert subset("spatial", J.LEFT_SHOULDER) == [
        {J.LEFT_SHOULDER, J.RIGHT_SHOULDER},
        {J.NOSE},
        {J.LEFT_ELBOW, J.LEFT_HIP},
    ]


def test_labels_outside_the_neighbourhood_are_minus_one() -> None:
    labels = partition_labels("arm_body_distance")
    assert labels[J.NOSE, J.LEFT_ANKLE] == -1
    assert labels[J.LEFT_WRIST, J.LEFT_WRIST] == 0


def test_registry_rejects_unknown_and_duplicate_names() -> None:
    with pytest.raises(KeyError, match="unknown partition strategy 'nope'"):
        adjacency_stack("nope")
    with pytest.raises(ValueError, match="already registered"):
        register_partition("distance", 2, lambda i, j: 0)
