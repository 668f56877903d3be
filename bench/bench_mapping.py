"""Time the body-point mapping of a 500-bone production rig (target: under 50 ms).

The rig is `core.synth.keypose_motion`'s performer (19 joints) dressed as a game or film rig:
five three-joint fingers per hand, twist bones in every limb segment, IK bones on a root on
the floor, hair chains and face bones on the head, helper bones on the trunk, and bones named
`Bone.NNN` so that no name helps. The mapping reads the shape from `SHAPE_FRAMES` frames of the motion, as
the detectors do (`skeleton.map_motion`). Prints the median of `--runs` runs and exits 1 if it
misses the target or maps a point to the wrong joint.

    python3 bench/bench_mapping.py [--runs 20]
"""

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from core.motion import Motion  # noqa: E402
from core.skeleton import SHAPE_FRAMES, map_motion  # noqa: E402
from core.synth import keypose_motion  # noqa: E402

TARGET_MS = 50.0
BONES = 500


def dressed_rig(n_bones=BONES):
    """(Motion with `n_bones` anonymous joints, {joint index: performer joint name})."""
    base, _ = keypose_motion(seed=4, n_keyposes=4)
    rng = np.random.default_rng(0)
    names = list(base.names)
    parents = list(base.parents)
    tracks = [base.positions[:, j] for j in range(base.n_joints)]

    def add(parent, track):
        parents.append(parent)
        tracks.append(track)
        names.append(f"extra{len(names)}")
        return len(names) - 1

    def chain(parent, step, count):
        for _ in range(count):
            parent = add(parent, tracks[parent] + step)

    index = {n: i for i, n in enumerate(names)}
    root = add(-1, base.positions[:, 0] * (1, 1, 0))
    parents[0] = root
    for side in ("Left", "Right"):
        wrist, elbow = index[f"{side}Wrist"], index[f"{side}Elbow"]
        along = tracks[wrist] - tracks[elbow]
        for digit in range(5):
            chain(wrist, along * 0.15 + (0, 0.015 * (digit - 2), 0), 3)
        for a, b in (("Shoulder", "Elbow"), ("Elbow", "Wrist"), ("Hip", "Knee"), ("Knee", "Ankle")):
            for t in (0.33, 0.66):
                add(index[side + a], (1 - t) * tracks[index[side + a]] + t * tracks[index[side + b]])
        add(add(root, tracks[root]), tracks[index[f"{side}Ankle"]])  # IK foot
    head, chest = index["Head"], index["Chest"]
    for _ in range(12):
        chain(head, rng.normal(0, 0.02, 3) + (0, 0.02, -0.03), 6)  # hair
    for _ in range(20):
        add(chest, tracks[chest] + rng.normal(0, 0.05, 3))  # helpers
    while len(names) < n_bones:
        add(head, tracks[head] + rng.normal(0, 0.04, 3))  # face
    order = sorted(range(len(names)), key=lambda j: _depth(parents, j))
    where = {j: k for k, j in enumerate(order)}
    motion = Motion(np.stack([tracks[j] for j in order], axis=1), [f"Bone.{k:03d}" for k in range(len(order))],
                    [where[parents[j]] if parents[j] >= 0 else -1 for j in order], base.fps, "dressed")
    return motion, {where[j]: base.names[j] for j in range(base.n_joints)}


def _depth(parents, j):
    d = 0
    while parents[j] >= 0:
        j, d = parents[j], d + 1
    return d


EXPECTED = {"pelvis": "Hips", "neck": "Neck", "head": "Head", "hip_l": "LeftHip", "knee_l": "LeftKnee",
            "foot_l": "LeftAnkle", "toe_l": "LeftToe", "shoulder_l": "LeftShoulder", "elbow_l": "LeftElbow",
            "hand_l": "LeftWrist"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    motion, original = dressed_rig()
    times, found = [], None
    for _ in range(args.runs):
        start = time.perf_counter()
        found = map_motion(motion, required=())
        times.append((time.perf_counter() - start) * 1000)
    ms = float(np.median(times))
    wrong = []
    for point, name in EXPECTED.items():
        for side in (("l", "r") if point.endswith("_l") else ("",)):
            p = point[:-1] + side if side else point
            want = name.replace("Left", "Right") if side == "r" else name
            got = original.get(motion.index(found.points[p])) if p in found.points else None
            if got != want:
                wrong.append(f"{p}: {got} (want {want})")
    print(f"mapping a {motion.n_joints}-bone rig ({motion.n_frames} frames, shape from {SHAPE_FRAMES}): "
          f"median {ms:.1f} ms over {args.runs} runs (target {TARGET_MS:.0f} ms)")
    if wrong:
        print("wrong joints: " + "; ".join(wrong))
    return 1 if wrong or ms > TARGET_MS else 0


if __name__ == "__main__":
    sys.exit(main())
