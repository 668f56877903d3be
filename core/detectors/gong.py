"""Gong, Bagdanov, Roca, Gonzàlez (AMDO 2010): local extrema of the pose-change energy.

The pose P_t is the 36 direction cosines of 12 bones (the cosines of each bone's angles to the
world x, y and z axes); the energy is E_t = |P_t - P_{t-1}|²; every local minimum and maximum
of E_t is a key pose. Faithful, so it over-detects: on noisy mocap nearly every other frame is
an extremum (the seed paper measured a ratio of detections to ground truth of about 20).

Choices where the paper leaves a detail open:
- The 12 bones: upper arm, forearm, thigh, shin and foot of each side, the trunk (pelvis→neck)
  and the head (neck→head); a bone runs from the head of one body point to the next.
- The curve is E_t · fps² (squared cosine change per second), so its values do not change with
  frame rate; that is a constant factor and leaves the extrema alone. E_0, which has no P_{-1},
  copies E_1, so the first frame is no extremum.
- `smoothing` (default 0 s, as the paper: none) is the width of an optional moving average on
  E_t before the extrema are read.
- A flat stretch counts once, at its middle. The curve is first rounded to a step of 1e-9 of its
  maximum: a held pose is then one flat minimum and a turn that is symmetric in time one
  extremum, not extrema in floating-point noise that would change with the rig's unit.
- Score: |E_t - mean E| / mean E, how far the extremum stands out of the curve's level.
"""

import numpy as np

from ..features import (
    bone_directions,
    bone_points,
    direction_cosines,
    frame_blocks,
    limb_bones,
    moving_average,
)
from .base import Detector, Param, local_maxima, register, usable_bones

BONES = limb_bones("upper_arm", "forearm", "thigh", "shin", "foot") + (("pelvis", "neck"), ("neck", "head"))
RESOLUTION = 1e-9  # of the curve's maximum: differences below it are rounding noise


def pose_energy(motion, mapping):
    """(T,) E_t = |P_t - P_{t-1}|² · fps², with E_0 = E_1; block by block, each with the frame before."""
    energy = np.empty(motion.n_frames)
    bones = usable_bones(BONES, mapping)
    for block in frame_blocks(motion.n_frames):
        start = max(block.start - 1, 0)
        cosines = direction_cosines(bone_directions(motion, mapping, bones, slice(start, block.stop)))
        change = np.diff(cosines, axis=0)
        energy[start + 1:block.stop] = np.einsum("ti,ti->t", change, change)
    energy *= motion.fps ** 2
    energy[0] = energy[1]
    return energy


@register
class GongDetector(Detector):
    name = "gong"
    label = "Pose-change extrema (Gong 2010)"
    description = "Gong et al. 2010: local minima and maxima of the 36-cosine pose-change energy"
    params = (
        Param("smoothing", 0.0, 0.0, 2.0, "s",
              "width of a moving average on the energy (0: none, as the paper)"),
    )
    body_points = bone_points(BONES)

    def _detect(self, motion, mapping):
        curve = pose_energy(motion, mapping)
        if self.values["smoothing"] > 0:
            curve = moving_average(curve, self.frames_of(self.values["smoothing"], motion.fps))
        step = RESOLUTION * curve.max()
        if step > 0:
            curve = np.round(curve / step) * step
        frames = np.sort(np.concatenate([local_maxima(curve), local_maxima(-curve)]))
        level = curve.mean()
        scores = np.abs(curve[frames] - level) / level if level > 0 else np.zeros(frames.size)
        return self.result(motion, frames, scores, curve)
