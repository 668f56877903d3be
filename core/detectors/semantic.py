"""Keypose's own detector, the default: the seed's idea (features → curve → peaks), made robust.

What the seed method (`energy`) misses, and what this does instead:
- Five distances are blind to the whole body (a hop, a squat, a deposit change them little).
  The features here, all in body heights, add the pelvis over the floor, the head and hands
  over the pelvis, each foot over the floor (contacts) and the forward reach of hands and feet
  in the body's own heading frame.
- The seed's energy Σ(f_t − f_t') is a curvature: large at a sharp turn, near zero across a
  broad extreme (the bottom of a slow squat, a long reach). Here each feature's *extremality*
  is its topographic prominence within ±w (how far it stands above the lowest value on both
  sides), less how far the window rises above it, so on a periodic motion faster than the
  window the crests still stand out and the half-way points score nothing
  (`features.extremality(strict=True)`). It is measured at
  several widths (ε, 2ε, 4ε, … `scales` of them) and averaged with weights that halve
  (`falloff`) as the width doubles, so sharp and broad extremes both count, the sharp ones
  most; the curve is its mean over the features: a key pose is a moment where much of the
  body is at an extreme at once.
- One global τ leaves quiet motions without key poses and floods lively ones. Here a peak is
  kept when its prominence on the curve is at least `prominence` times the curve's highest
  value within ±`context` seconds: a relative threshold, local enough for a long take.
- A maximum a few frames from a bigger one counted again. Here peaks are at least
  `separation` seconds apart, the more prominent winning.
Still motion has no key pose: a peak under STILL body heights is noise, not a pose.
The score of a key pose is its prominence relative to that local highest value, in [0, 1].
O(T) per scale (running minima and maxima by blocks); the peak picking runs over the maxima.

Defaults were chosen on the HDM05 clips of ../shared/mocap with one actor held out (README).
"""

import numpy as np

from ..features import extremality, running_extremes
from ..peaks import find_peaks, separate
from ..skeleton import body_size
from .base import Detector, Param, register
from .energy import DISTANCE_PAIRS, pair_distances

SIDES = ("l", "r")
FLOOR_PERCENTILE = 2.0  # of the lowest foot point per frame: the floor, robust to a glitch
STILL = 0.01  # body heights of mean extremality: below this a peak is jitter, not a pose


def heading(motion, mapping):
    """(T, 2) unit forward vectors in the ground plane, perpendicular to the hip line."""
    across = motion.joint(mapping["hip_l"]) - motion.joint(mapping["hip_r"])
    forward = np.stack([-across[:, 1], across[:, 0]], axis=1)  # +X across turns to +Y forward
    norm = np.linalg.norm(forward, axis=1, keepdims=True)
    return forward / np.where(norm > 0, norm, 1.0)


def whole_body_features(motion, mapping):
    """(T, 15) in body heights: the seed's distances, heights over floor and pelvis, forward reach."""
    z = {p: motion.joint(j)[:, 2] for p, j in mapping.items()}
    lowest = np.min([z[p] for p in mapping if p.startswith(("foot_", "toe_"))], axis=0)
    floor = np.percentile(lowest, FLOOR_PERCENTILE)
    pelvis = motion.joint(mapping["pelvis"])
    forward = heading(motion, mapping)
    columns = list(pair_distances(motion, mapping).T)
    columns += [z["pelvis"] - floor, z["head"] - z["pelvis"]]
    for s in SIDES:
        columns += [z[f"hand_{s}"] - z["pelvis"], z[f"foot_{s}"] - floor]
        for limb in ("hand", "foot"):
            offset = motion.joint(mapping[f"{limb}_{s}"])[:, :2] - pelvis[:, :2]
            columns.append(np.sum(offset * forward, axis=1))
    return np.stack(columns, axis=1) / body_size(motion, mapping)


@register
class SemanticDetector(Detector):
    name = "semantic"
    label = "Semantic extremes (Keypose)"
    description = "whole-body features at several time scales; prominent, separated extremes"
    params = (
        Param("epsilon", 0.3, 0.02, 5.0, "s", "smallest half-width of the extremality windows"),
        Param("scales", 5, 1, 8, "", "number of window widths, each twice the last", integer=True),
        Param("falloff", 0.5, 0.0, 1.0, "", "weight of each wider window relative to the last"),
        Param("prominence", 0.3, 0.0, 1.0, "", "a key pose's prominence over the local highest peak"),
        Param("separation", 0.25, 0.0, 10.0, "s", "minimum time between key poses"),
        Param("context", 2.0, 0.1, 600.0, "s", "half-width of the neighbourhood the prominence is relative to"),
    )
    body_points = tuple(sorted({p for pair in DISTANCE_PAIRS for p in pair} | {"pelvis", "head", "hip_l", "hip_r"}))

    def _detect(self, motion, mapping):
        v = self.values
        # one feature at a time: contiguous rows run several times faster, and an hour's
        # temporaries stay one feature's size
        features = np.ascontiguousarray(whole_body_features(motion, mapping).T)
        weights = v["falloff"] ** np.arange(v["scales"])
        widths = [self.frames_of(v["epsilon"] * 2 ** k, motion.fps) for k in range(v["scales"])]
        curve = 0.0
        for w, width in zip(weights, widths):
            for feature in features:
                curve = curve + w * extremality(feature, width, strict=True)
        curve /= weights.sum() * len(features)
        peaks, prom = find_peaks(curve, min_height=STILL)
        context = self.frames_of(v["context"], motion.fps)
        local_top = np.maximum(*running_extremes(curve, context, np.maximum))[peaks]
        relative = prom / np.where(local_top > 0, local_top, 1.0)
        keep = relative >= v["prominence"]
        frames = separate(peaks[keep], relative[keep], self.frames_of(v["separation"], motion.fps))
        scores = relative[keep][np.searchsorted(peaks[keep], frames)]
        warnings = [] if frames.size else [f"{motion.label}: no pose stands out; the motion may be still"]
        return self.result(motion, frames, np.clip(scores, 0.0, 1.0), curve, None, warnings)
