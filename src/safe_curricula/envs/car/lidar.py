"""Safety-Gymnasium's aliased pseudo-lidar, vectorised over sub-envs and objects (car_tasks.md §3).

The reference loops over objects in Python with complex numbers (3.3 ms per step in Safety-Goal,
8x the physics); here one ``arctan2`` and three ``np.maximum.at`` scatters cover every object of
every sub-env at once.
"""

from __future__ import annotations

import numpy as np

NUM_BINS = 16
MAX_DIST = 3.0
BIN_SIZE = 2 * np.pi / NUM_BINS


def ego_xy(points: np.ndarray, agent_pos: np.ndarray, agent_rot: np.ndarray) -> np.ndarray:
    """Object xy in each agent's body frame: ``((p_x, p_y, 0) - a) @ R``, keeping x and y.

    ``points`` (n, m, 2) or (m, 2) world xy, ``agent_pos`` (n, 3), ``agent_rot`` (n, 3, 3)
    row-major body-to-world rotations. The agent's height enters through tilt exactly as in the
    reference, which drops the object z to 0 but not the agent's.
    """
    n = agent_pos.shape[0]
    points = np.broadcast_to(points, (n, *points.shape[-2:]))
    offset = np.concatenate([points, np.zeros((*points.shape[:2], 1))], axis=-1) - agent_pos[:, None, :]
    return np.matmul(offset, agent_rot[:, :, :2])


def pseudo_lidar(ego: np.ndarray, lidar_of_point: np.ndarray, num_lidars: int) -> np.ndarray:
    """Readings (n, num_lidars * 16) for ego-frame points ``ego`` (n, m, 2).

    Point ``j`` feeds lidar ``lidar_of_point[j]`` (one lidar per object type); each lidar is the
    element-wise max over its points. Reading ``max(0, 3 - d) / 3`` goes into the bin of the angle
    from body +x; with aliasing the two neighbours get ``alpha`` and ``1 - alpha`` times it, alpha
    being the position inside the bin. All lidars of all sub-envs are filled by the same scatters.
    """
    n = ego.shape[0]
    distance = np.hypot(ego[..., 0], ego[..., 1])
    angle = np.mod(np.arctan2(ego[..., 1], ego[..., 0]), 2 * np.pi)
    bin_float = angle / BIN_SIZE
    bins = np.floor(bin_float).astype(np.int64)
    alpha = bin_float - bins
    bins %= NUM_BINS  # an angle rounding up to exactly 2*pi belongs to bin 0 (alpha is then 0)
    reading = np.maximum(0.0, MAX_DIST - distance) / MAX_DIST
    out = np.zeros((n, num_lidars * NUM_BINS))
    flat = out.reshape(-1)
    row = (np.arange(n) * num_lidars * NUM_BINS)[:, None] + np.asarray(lidar_of_point) * NUM_BINS
    np.maximum.at(flat, (row + bins).ravel(), reading.ravel())
    np.maximum.at(flat, (row + (bins + 1) % NUM_BINS).ravel(), (alpha * reading).ravel())
    np.maximum.at(flat, (row + (bins - 1) % NUM_BINS).ravel(), ((1 - alpha) * reading).ravel())
    return out
