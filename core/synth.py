"""Procedural motions with known key poses: for tests, benchmarks and the demo.

A humanoid (CMU-BVH-style bone names, about 1.75 m tall, Z up) holds a neutral pose, swings
out to a random extreme pose and back along a cosine bump, again and again. The extremes are
the key poses: every joint angle turns back there, so every body-point distance is extremal.
Rests at the neutral pose are longer than the swings, so the neutral pose is no key pose.
"""

import numpy as np

from .motion import Rig
from .rotations import euler_matrix

# name, parent, head offset from the parent's head (metres, Z up, +X is the body's left),
# joint-angle range in degrees for the extremes (x, y, z)
SKELETON = (
    ("Hips", None, (0.0, 0.0, 0.95), (0, 0, 0)),
    ("LeftHip", "Hips", (0.09, 0.0, -0.05), (80, 20, 30)),
    ("LeftKnee", "LeftHip", (0.0, 0.0, -0.42), (100, 0, 0)),
    ("LeftAnkle", "LeftKnee", (0.0, 0.0, -0.42), (30, 0, 10)),
    ("LeftToe", "LeftAnkle", (0.0, -0.12, -0.06), (20, 0, 0)),
    ("RightHip", "Hips", (-0.09, 0.0, -0.05), (80, 20, 30)),
    ("RightKnee", "RightHip", (0.0, 0.0, -0.42), (100, 0, 0)),
    ("RightAnkle", "RightKnee", (0.0, 0.0, -0.42), (30, 0, 10)),
    ("RightToe", "RightAnkle", (0.0, -0.12, -0.06), (20, 0, 0)),
    ("Spine", "Hips", (0.0, 0.0, 0.12), (25, 15, 20)),
    ("Chest", "Spine", (0.0, 0.0, 0.2), (15, 10, 15)),
    ("Neck", "Chest", (0.0, 0.0, 0.2), (20, 10, 20)),
    ("Head", "Neck", (0.0, 0.0, 0.1), (20, 10, 30)),
    ("LeftShoulder", "Chest", (0.18, 0.0, 0.15), (90, 60, 90)),
    ("LeftElbow", "LeftShoulder", (0.28, 0.0, 0.0), (0, 0, 120)),
    ("LeftWrist", "LeftElbow", (0.25, 0.0, 0.0), (20, 20, 20)),
    ("RightShoulder", "Chest", (-0.18, 0.0, 0.15), (90, 60, 90)),
    ("RightElbow", "RightShoulder", (-0.28, 0.0, 0.0), (0, 0, 120)),
    ("RightWrist", "RightElbow", (-0.25, 0.0, 0.0), (20, 20, 20)),
)
TAIL_LENGTH = 0.08  # of leaf bones, which have no child to point at


def keypose_rig(n_keyposes=6, fps=120.0, seed=0, swing_s=0.9, rest_s=0.8):
    """A Rig and the frames (0-based) of its key poses."""
    rng = np.random.default_rng(seed)
    names = tuple(s[0] for s in SKELETON)
    parents = tuple(-1 if s[1] is None else names.index(s[1]) for s in SKELETON)
    offsets = np.array([s[2] for s in SKELETON])
    ranges = np.radians(np.array([s[3] for s in SKELETON], dtype=float))
    rest_heads = offsets.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            rest_heads[j] += rest_heads[p]
    rest_tails = rest_heads + np.array([0.0, 0.0, TAIL_LENGTH])
    for j, p in enumerate(parents):
        if p >= 0:
            rest_tails[p] = rest_heads[j]

    # sampled from continuous time, so the same motion comes out at any frame rate
    cycle = swing_s + rest_s
    t = np.arange(int(round((rest_s + n_keyposes * cycle) * fps))) / fps
    k = np.floor((t - rest_s) / cycle).astype(int)
    phase = (t - rest_s) - k * cycle
    active = (k >= 0) & (k < n_keyposes) & (phase < swing_s)
    extremes = rng.uniform(-1.0, 1.0, (max(n_keyposes, 1),) + ranges.shape) * ranges  # one, unused, if none
    bump = np.where(active, 0.5 - 0.5 * np.cos(2 * np.pi * phase / swing_s), 0.0)
    euler = bump[:, None, None] * extremes[np.clip(k, 0, len(extremes) - 1)]
    truth = np.round((rest_s + np.arange(n_keyposes) * cycle + swing_s / 2) * fps).astype(int)
    local = euler_matrix(euler, "ZYX")  # Rx @ Ry @ Rz
    sway = 0.02 * np.sin(2 * np.pi * t / t[-1])
    root = rest_heads[0] + np.stack([sway, np.zeros_like(t), np.zeros_like(t)], axis=1)
    return Rig(names, parents, rest_heads, rest_tails, root, local, float(fps),
               source=f"synthetic(seed={seed})"), truth


def keypose_motion(**kwargs):
    """A Motion and the frames of its key poses (see `keypose_rig`)."""
    rig, truth = keypose_rig(**kwargs)
    return rig.motion(), truth
