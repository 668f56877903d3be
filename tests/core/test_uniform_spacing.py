"""The floor every method must beat: one key pose per interval, half an interval in."""

import numpy as np

from core import synth
from core.detectors import detect


def test_a_key_pose_every_interval_starting_half_an_interval_in():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=10)
    kp = detect(motion, "uniform", interval=0.5)  # 5 frames
    assert list(kp.frames) == list(range(2, motion.n_frames, 5))
    assert list(kp.scores) == [1.0] * kp.frames.size


def test_an_interval_shorter_than_a_frame_keys_every_frame():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=10)
    kp = detect(motion.frames(0, 7), "uniform", interval=0.01)
    assert list(kp.frames) == list(range(7))


def test_a_single_frame_is_enough():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=10)
    assert list(detect(motion.frames(0, 1), "uniform", interval=0.1).frames) == [0]
    assert np.asarray(detect(motion.frames(0, 1), "uniform").frames).dtype == np.int64
