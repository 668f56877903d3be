"""The semantic-consistency metric: near zero for random key poses, clear for known ones."""

import numpy as np

from core import synth
from core.consistency import Alignment, pair_consistency
from core.motion import Motion
from core.propagate import normalised_poses, warp_path


def performers():
    """Two 'actors' doing the same moves: different timing, size, place and heading."""
    a, keys_a = synth.keypose_motion(n_keyposes=6, seed=11)
    b, keys_b = synth.keypose_motion(n_keyposes=6, seed=11, swing_s=1.2, rest_s=0.6)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about Z
    b = Motion(1.15 * b.positions @ turn.T + [2.0, -1.0, 0.0], b.names, b.parents, b.fps)
    return a, keys_a, b, keys_b


def test_normalised_poses_ignore_size_place_and_heading():
    a, _, _, _ = performers()
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved = Motion(2.0 * a.positions @ turn.T + [5.0, 3.0, 0.0], a.names, a.parents, a.fps)
    np.testing.assert_allclose(normalised_poses(moved), normalised_poses(a), atol=1e-9)


def test_dtw_path_is_monotone_and_finds_a_time_warp():
    t = np.linspace(0, 1, 80)
    a = np.sin(2 * np.pi * t)[:, None]
    b = np.sin(2 * np.pi * t ** 1.5)[:, None]
    path, _cost = warp_path(a, b)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (79, 79)
    assert np.all(np.diff(path, axis=0) >= 0) and np.all(np.diff(path, axis=0).sum(axis=1) >= 1)
    # the peak of a (t = 0.25) aligns with the peak of b (t^1.5 = 0.25)
    peak_b = path[path[:, 0] == 20, 1].mean()
    assert abs(peak_b - 0.25 ** (1 / 1.5) * 79) < 3


def test_known_key_poses_lift_far_over_chance():
    a, keys_a, b, keys_b = performers()
    alignment = Alignment.of(a, b)
    hit, chance, n = pair_consistency(alignment, keys_a, keys_b)
    assert n == 6 and hit >= 5
    assert 100 * (hit - chance) / n > 50


def test_random_key_poses_lift_near_zero():
    a, keys_a, b, keys_b = performers()
    alignment = Alignment.of(a, b)
    rng = np.random.default_rng(3)
    lifts = []
    for _ in range(40):
        ra = np.sort(rng.choice(a.n_frames, 6, replace=False))
        rb = np.sort(rng.choice(b.n_frames, 6, replace=False))
        hit, chance, n = pair_consistency(alignment, ra, rb, n_random=20, seed=int(rng.integers(1 << 30)))
        lifts.append(100 * (hit - chance) / n)
    assert abs(np.mean(lifts)) < 5
