"""Pseudo-lidar against the worked values of car_tasks.md §3 / checklist item 5."""

import numpy as np
import pytest

from safe_curricula.envs.car.lidar import ego_xy, pseudo_lidar


def lidar_of(*points) -> np.ndarray:
    """One lidar, one sub-env, agent at the origin with yaw 0."""
    ego = np.asarray(points, dtype=float).reshape(1, -1, 2)
    return pseudo_lidar(ego, np.zeros(ego.shape[1], dtype=int), 1)[0]


def test_object_straight_ahead_of_body_x_lights_bin_0_and_its_lower_neighbour():
    bins = lidar_of((1.0, 0.0))
    assert bins[0] == pytest.approx(2 / 3)
    assert bins[15] == pytest.approx(2 / 3)  # alpha = 0: the lower neighbour gets the full reading
    assert np.count_nonzero(bins) == 2


def test_object_on_a_bin_edge_splits_between_bins_3_and_4():
    bins = lidar_of((0.0, 1.5))
    np.testing.assert_allclose(bins[[3, 4]], [0.5, 0.5], atol=1e-9)
    assert bins.sum() == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(
    "point, expected",
    [
        ((0.5 * np.cos(0.3), 0.5 * np.sin(0.3)), {15: 0.1967, 0: 0.8333, 1: 0.6366}),
        ((-2.0, -0.1), {7: 0.2902, 8: 0.3325, 9: 0.0423}),
    ],
)
def test_worked_examples_with_aliasing(point, expected):
    bins = lidar_of(point)
    for index, value in expected.items():
        assert bins[index] == pytest.approx(value, abs=1e-4)
    others = np.delete(bins, list(expected))
    assert not others.any()


def test_objects_at_or_beyond_three_metres_are_invisible():
    assert not lidar_of((3.0, 0.0), (0.0, -4.0), (-2.2, 2.2)).any()


def test_two_objects_in_one_bin_take_the_max_not_the_sum():
    near, far = (1.0, 0.05), (2.0, 0.1)
    both = lidar_of(near, far)
    np.testing.assert_allclose(both, np.maximum(lidar_of(near), lidar_of(far)))
    assert both[0] == pytest.approx(lidar_of(near)[0])


def test_each_object_type_fills_its_own_lidar_block_per_sub_env():
    ego = np.array([[[1.0, 0.0], [0.0, 1.5]], [[0.0, 1.5], [1.0, 0.0]]])
    out = pseudo_lidar(ego, np.array([0, 1]), 2)
    assert out.shape == (2, 32)
    np.testing.assert_allclose(out[0, :16], lidar_of((1.0, 0.0)))
    np.testing.assert_allclose(out[0, 16:], lidar_of((0.0, 1.5)))
    np.testing.assert_allclose(out[1, :16], lidar_of((0.0, 1.5)))


def test_ego_frame_uses_the_body_axes_and_ignores_object_height():
    yaw = np.pi / 2  # body +x points along world +y
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    agent = np.array([[1.0, 2.0, 0.1]])
    ego = ego_xy(np.array([[1.0, 3.0], [0.0, 2.0]]), agent, rot[None])
    np.testing.assert_allclose(ego[0], [[1.0, 0.0], [0.0, 1.0]], atol=1e-12)
