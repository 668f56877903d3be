"""Structural mapping at the edges: units, axes, mirrored and rest-only rigs, missing bones,
names that contradict the shape, and skeletons that are no humanoid."""

import numpy as np
import pytest

from core.detectors import DETECTORS, detect
from core.detectors.gong import pose_energy
from core.errors import MappingError
from core.motion import Motion
from core.rotations import euler_matrix
from core.skeleton import map_body_points, map_motion, map_rig
from core.synth import keypose_motion, keypose_rig


def anonymous(motion, positions=None, drop=()):
    """The motion with bones `Bone.NNN` (and without the joints named in `drop`)."""
    keep = [j for j, n in enumerate(motion.names) if n not in drop]
    parents = []
    for j in keep:
        p = motion.parents[j]
        while p >= 0 and p not in keep:
            p = motion.parents[p]
        parents.append(keep.index(p) if p >= 0 else -1)
    pos = motion.positions if positions is None else positions
    return Motion(pos[:, keep], [f"Bone.{k:03d}" for k in range(len(keep))], parents, motion.fps, "anonymous")


def named(motion, found):
    """{point: original joint name} of a mapping of `anonymous(motion)` (same joint order)."""
    return {p: motion.names[int(b.split(".")[1])] for p, b in found.points.items()}


def test_unit_up_axis_and_rotation_do_not_change_the_joints(cmu_clip):
    expected = map_body_points(cmu_clip.names, cmu_clip.parents)
    expected.pop("spine"), expected.pop("chest")
    y_up = euler_matrix(np.radians([[-90.0, 0, 0]]), "XYZ")[0]
    tilted = euler_matrix(np.radians([[30.0, 70, -120]]), "XYZ")[0]
    for scale, turn in ((100.0, np.eye(3)), (1 / 0.0254, y_up), (1.0, tilted), (0.01, tilted @ y_up)):
        found = named(cmu_clip, map_motion(anonymous(cmu_clip, scale * cmu_clip.positions @ turn.T)))
        assert {p: found[p] for p in expected} == expected, (scale, turn)


def test_names_give_the_sides_of_a_mirrored_rig(cmu_clip):
    mirrored = Motion(cmu_clip.positions * (-1, 1, 1), cmu_clip.names, cmu_clip.parents, cmu_clip.fps)
    found = map_motion(mirrored)
    assert found.points["hip_l"] == "LeftHip" and found.points["hand_r"] == "RightWrist"
    assert found.evidence["hip_l"] == "both"


def test_facing_gives_the_sides_where_names_do_not(cmu_clip):
    found = map_motion(anonymous(cmu_clip))
    assert named(cmu_clip, found)["knee_l"] == "LeftKnee" and named(cmu_clip, found)["elbow_r"] == "RightElbow"
    assert found.evidence["knee_l"] == "structure" and not found.warnings


def test_a_rest_pose_alone_maps_a_t_pose_rig():
    rig, _ = keypose_rig(seed=1)
    names = [f"Bone.{j:03d}" for j in range(len(rig.names))]
    found = map_rig(names, rig.parents, rig.rest_heads)
    original = {p: rig.names[names.index(b)] for p, b in found.points.items()}
    for point, name in (("hip_l", "LeftHip"), ("knee_l", "LeftKnee"), ("foot_r", "RightAnkle"),
                        ("toe_r", "RightToe"), ("shoulder_l", "LeftShoulder"), ("elbow_r", "RightElbow"),
                        ("hand_l", "LeftWrist"), ("neck", "Neck"), ("head", "Head"), ("pelvis", "Hips")):
        assert original[point] == name, point


def test_the_shape_wins_over_names_that_contradict_it_with_a_warning():
    performer = keypose_motion(seed=5, n_keyposes=3)[0]
    swap = {"LeftKnee": "LeftAnkle", "LeftAnkle": "LeftKnee"}
    names = [swap.get(n, n) for n in performer.names]
    found = map_motion(Motion(performer.positions, names, performer.parents, performer.fps))
    assert found.points["knee_l"] == "LeftAnkle"  # the joint named ankle is where the knee bends
    assert found.evidence["knee_l"] == "structure"
    assert any("knee_l" in w and "shape is used" in w for w in found.warnings)


def test_a_skirt_below_the_pelvis_is_no_pair_of_legs(cmu_clip):
    # two cloth chains that bend like the left leg at 0.8 of its size, exactly symmetric (the
    # real legs are not quite): only their length tells them from the legs
    names, parents = list(cmu_clip.names), list(cmu_clip.parents)
    tracks = list(np.moveaxis(cmu_clip.positions, 1, 0))
    hips = names.index("Hips")
    for side in (1, -1):
        parent = hips
        for joint in ("LeftHip", "LeftKnee", "LeftAnkle", "LeftToe"):
            offset = 0.8 * (tracks[names.index(joint)] - tracks[hips])
            parents.append(parent)
            tracks.append(tracks[hips] + offset * (side, 1, 1) + (0, 0.05, 0))
            names.append(f"cloth{side}_{joint}")
            parent = len(names) - 1
    found = map_motion(anonymous(Motion(np.stack(tracks, axis=1), names, parents, cmu_clip.fps)))
    skirt = Motion(np.stack(tracks, axis=1), names, parents, cmu_clip.fps)
    assert named(skirt, found)["knee_l"] == "LeftKnee" and named(skirt, found)["foot_r"] == "RightAnkle"


def test_legs_from_a_pelvis_bone_below_the_hip_bone_map():
    # Daz Genesis: hip -> pelvis -> both thighs, hip -> abdomen: the legs' fork sits on the hip
    performer = keypose_motion(seed=5, n_keyposes=3)[0]
    names = ["Bone.hip", "Bone.pelvis"] + [f"Bone.{j:03d}" for j in range(1, performer.n_joints)]
    parents = [-1, 0] + [1 if performer.names[j].endswith("Hip") else (0 if p == 0 else p + 1)
                         for j, p in enumerate(performer.parents) if j]
    positions = np.concatenate([performer.positions[:, :1], performer.positions], axis=1)
    found = map_motion(Motion(positions, names, parents, performer.fps))
    original = {p: performer.names[names.index(b) - 1] for p, b in found.points.items()}
    assert found.points["pelvis"] == "Bone.hip"
    assert original["hip_l"] == "LeftHip" and original["knee_r"] == "RightKnee" and original["neck"] == "Neck"


def test_overrides_win_over_shape_and_names():
    performer = keypose_motion(seed=5, n_keyposes=3)[0]
    found = map_motion(performer, overrides={"hand_l": "LeftElbow"})
    assert found.points["hand_l"] == "LeftElbow" and found.evidence["hand_l"] == "override"


def test_a_limb_point_must_lie_below_the_point_above_it():
    # names alone: the decoy calf.L, listed first and as deep, hangs from a prop, not the thigh
    names = ["pelvis", "prop", "calf.L", "thigh_l", "calf_l", "foot_l"]
    parents = [-1, 0, 1, 0, 3, 4]
    assert map_body_points(names, parents, required=("knee_l",))["knee_l"] == "calf_l"


@pytest.mark.parametrize("missing", [("LeftToe", "RightToe"), ("Neck",),
                                     ("LeftCollar", "RightCollar", "lhand", "rhand", "LFingers", "RFingers",
                                      "LThumb", "RThumb")])
def test_every_method_runs_on_a_rig_without_some_bones(cmu_clip, missing):
    rig = anonymous(cmu_clip, drop=missing)
    found = map_motion(rig, required=())
    lacking = {"LeftToe": "toe_l", "RightToe": "toe_r", "Neck": "neck"}
    assert not any(lacking.get(m) in found.points for m in missing)
    for method in DETECTORS:
        keyposes = detect(rig, method)
        assert keyposes.n_frames == rig.n_frames
        needs = [lacking[m] for m in missing if m in lacking and lacking[m] in DETECTORS[method].body_points]
        if needs:
            assert any(needs[0] in w for w in keyposes.warnings), (method, keyposes.warnings)


def test_gong_without_toes_leaves_out_the_foot_bones_and_says_so(cmu_clip):
    toeless = anonymous(cmu_clip, drop=("LeftToe", "RightToe"))
    keyposes = detect(toeless, "gong")
    assert any("toe_l" in w for w in keyposes.warnings) and keyposes.frames.size
    assert "toe_l" not in keyposes.body_points
    # its energy is the full rig's without the two foot bones, and not the full rig's
    full = map_body_points(cmu_clip.names, cmu_clip.parents)
    without = {p: b for p, b in full.items() if not p.startswith("toe")}
    found = map_motion(toeless, required=()).points
    assert np.allclose(pose_energy(toeless, found), pose_energy(cmu_clip, without))
    assert not np.allclose(pose_energy(cmu_clip, full), pose_energy(cmu_clip, without))


def chain_rig(points, parents):
    pos = np.asarray(points, dtype=float)
    wobble = np.linspace(0, 0.05, 20)[:, None, None] * np.sin(np.arange(len(points)))[None, :, None]
    return Motion(pos[None] + wobble, [f"Bone.{j:03d}" for j in range(len(points))], parents, 30.0)


def quadruped():
    pts = [(0, 0, 1), (0, -0.5, 1), (0, -1, 1), (0, -1.3, 1.4), (0, -1.5, 1.5), (0, 0.5, 1), (0, 0.9, 1)]
    parents = [-1, 0, 1, 2, 3, 0, 5]
    for top, x in ((0, 0.2), (0, -0.2), (2, 0.2), (2, -0.2)):
        base = len(pts)
        y = pts[top][1]
        pts += [(x, y, 0.9), (x, y - 0.1, 0.5), (x, y, 0.1), (x, y - 0.1, 0)]
        parents += [top, base, base + 1, base + 2]
    return chain_rig(pts, parents)


@pytest.mark.parametrize("rig", [
    chain_rig([(0, 0, 0), (0, 0, 1), (0, 0.1, 2)], [-1, 0, 1]),
    quadruped(),
    chain_rig([(0, -0.3 * k, 1 - 0.01 * k) for k in range(12)], [-1] + list(range(11))),
], ids=["3-bone chain", "quadruped", "tail"])
def test_a_rig_that_is_no_humanoid_gets_an_error_saying_what_it_has(rig):
    with pytest.raises(MappingError, match="not a humanoid") as error:
        map_motion(rig)
    assert "bones" in str(error.value) or "limb chains" in str(error.value)
    if rig.n_joints > 20:
        assert "limb chains" in str(error.value)
