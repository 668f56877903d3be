"""`map_rig` / `map_motion`: what decides each body point, overrides, errors, and the body size.

The synthetic performer (19 joints, named like a CGSpeed BVH) and hand-built stick figures
give the truths: the joint of each role is known by construction.
"""

import numpy as np
import pytest

from core.errors import MappingError
from core.motion import Motion
from core.skeleton import BODY_POINTS, body_size, map_body_points, map_motion, map_rig
from core.synth import keypose_motion


@pytest.fixture(scope="module")
def performer():
    return keypose_motion(seed=5, n_keyposes=3)[0]


TRUTH = {"pelvis": "Hips", "spine": "Spine", "chest": "Chest", "neck": "Neck", "head": "Head",
         "shoulder_l": "LeftShoulder", "elbow_l": "LeftElbow", "hand_l": "LeftWrist", "hip_l": "LeftHip",
         "knee_l": "LeftKnee", "foot_l": "LeftAnkle", "toe_l": "LeftToe", "shoulder_r": "RightShoulder",
         "elbow_r": "RightElbow", "hand_r": "RightWrist", "hip_r": "RightHip", "knee_r": "RightKnee",
         "foot_r": "RightAnkle", "toe_r": "RightToe"}


def anonymous(motion, positions=None):
    pos = motion.positions if positions is None else positions
    return Motion(pos, [f"Bone.{j:03d}" for j in range(motion.n_joints)], motion.parents, motion.fps)


def original(motion, found):
    return {p: motion.names[int(b.split(".")[1])] for p, b in found.points.items()}


def test_names_alone_decide_every_point_without_positions(performer):
    found = map_rig(performer.names, performer.parents)
    assert found.points == TRUTH
    assert set(found.evidence.values()) == {"name"} and found.warnings == []


def test_a_motion_with_no_frames_maps_by_its_names(performer):
    found = map_motion(performer.frames(0, 0))
    assert found.points == TRUTH and set(found.evidence.values()) == {"name"} and found.warnings == []


def test_name_and_shape_agreeing_say_both(performer):
    found = map_motion(performer)
    assert found.points == TRUTH
    assert found.evidence == {p: "both" for p in BODY_POINTS} and not found.warnings


def test_the_shape_alone_maps_an_anonymous_rig(performer):
    rig = anonymous(performer)
    found = map_motion(rig)
    assert original(performer, found) == TRUTH
    assert set(found.evidence.values()) == {"structure"}
    # map_body_points reads the same shape when given the positions
    assert map_body_points(rig.names, rig.parents, positions=performer.positions[:4]) == found.points


def test_a_single_frame_is_a_shape_to_map(performer):
    found = map_motion(anonymous(performer).frames(0, 1))
    assert original(performer, found)["knee_l"] == "LeftKnee"
    assert original(performer, found)["hand_r"] == "RightWrist"


def test_a_bad_sampled_frame_leaves_the_mapping_to_the_names(performer):
    for frame in (0, performer.n_frames - 1):  # the first and the last frame are always read
        positions = performer.positions.copy()
        positions[frame, 3] = np.nan
        found = map_motion(Motion(positions, performer.names, performer.parents, performer.fps))
        assert found.points == TRUTH
        assert set(found.evidence.values()) == {"name"}, frame
        assert found.warnings == [], frame  # no shape was tried: the detector names the bad frame


def test_the_shape_is_read_from_frames_spread_over_the_take(performer):
    # 16 frames from first to last: bad frames between two of them are not read
    samples = np.linspace(0, performer.n_frames - 1, 16).astype(int)
    positions = performer.positions.copy()
    positions[samples[3] + 1:samples[4], 3] = np.nan
    found = map_motion(Motion(positions, performer.names, performer.parents, performer.fps))
    assert found.evidence["knee_l"] == "both"


def test_overrides_win_with_or_without_positions(performer):
    for positions in (None, performer.positions[:8]):
        found = map_rig(performer.names, performer.parents, positions, {"hand_l": "LeftElbow", "knee_r": ""},
                        required=("hand_l", "knee_r"))
        assert found.points["hand_l"] == "LeftElbow" and found.evidence["hand_l"] == "override"
        assert found.points["knee_r"] == "RightKnee"  # an empty override is no override
        assert found.evidence["knee_r"] != "override"


def test_an_override_of_an_unknown_point_or_bone_is_refused(performer):
    with pytest.raises(MappingError, match="unknown body point 'kneecap'; body points are pelvis, spine, "
                       "chest, neck, head, shoulder_l,") as error:
        map_rig(performer.names, performer.parents, overrides={"kneecap": "LeftKnee"})
    assert error.value.missing == ("kneecap",)
    with pytest.raises(MappingError, match="body point knee_l: the rig has no bone named 'Knee'") as error:
        map_rig(performer.names, performer.parents, overrides={"knee_l": "Knee"})
    assert error.value.missing == ("knee_l",)


def test_a_shape_that_is_no_humanoid_falls_back_on_complete_names(performer):
    flat = np.zeros((1, performer.n_joints, 3))
    found = map_rig(performer.names, performer.parents, flat)
    assert found.points == TRUTH and set(found.evidence.values()) == {"name"}
    assert len(found.warnings) == 1
    assert "not a humanoid" in found.warnings[0] and "mapped from the bone names alone" in found.warnings[0]


def test_a_shape_that_is_no_humanoid_and_incomplete_names_name_what_is_missing(performer):
    names = list(performer.names)
    names[names.index("LeftKnee")] = "Bone.1"
    with pytest.raises(MappingError, match="not a humanoid") as error:
        map_rig(names, performer.parents, np.zeros((1, len(names), 3)))
    assert error.value.missing == ("knee_l",)
    # points the method does not need are no reason to fail
    found = map_rig(names, performer.parents, np.zeros((1, len(names), 3)), required=("hip_l", "head"))
    assert "knee_l" not in found.points and found.points["hip_l"] == "LeftHip"


@pytest.mark.parametrize("n", [40, 41])
def test_the_missing_points_error_lists_at_most_40_bones(n):
    names = [f"bone{k:02d}" for k in range(n)]
    with pytest.raises(MappingError) as error:
        map_rig(names, [-1] + list(range(n - 1)), required=("knee_l", "hand_r"))
    message = str(error.value)
    assert error.value.missing == ("knee_l", "hand_r")
    assert message.startswith("cannot find body points knee_l, hand_r among the bones bone00, bone01")
    assert "bone39" in message and "bone40" not in message
    assert message.endswith(("…" if n > 40 else "bone39") + "; set them by hand (body-point override)")


def test_a_point_not_required_may_be_missing(performer):
    names = [n if n != "LeftToe" else "Bone.x" for n in performer.names]
    found = map_rig(names, performer.parents, required=("hip_l",))
    assert "toe_l" not in found.points and "toe_l" not in found.evidence
    assert list(found.points) == [p for p in BODY_POINTS if p != "toe_l"]  # in body-point order


# a stick figure standing still: legs 0.5 + 0.4 (left) and 0.45 + 0.35 (right), pelvis to head 0.7
STICK = {"pelvis": (0, 0, 1), "hip_l": (0.1, 0, 1), "knee_l": (0.1, 0, 0.5), "foot_l": (0.1, 0, 0.1),
         "hip_r": (-0.1, 0, 1), "knee_r": (-0.1, 0, 0.55), "foot_r": (-0.1, 0, 0.2), "head": (0, 0, 1.7)}
STICK_PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0]
STICK_SIZE = (0.9 + 0.8) / 2 + 0.7


def stick(factors):
    """The stick figure scaled about the origin by one factor per frame (NaN: a lost frame)."""
    pos = np.array(list(STICK.values()), dtype=float)
    return Motion(np.asarray(factors, dtype=float)[:, None, None] * pos, list(STICK), STICK_PARENTS, 30.0)


def test_body_size_is_mean_leg_plus_trunk():
    assert body_size(stick([1.0]), {p: p for p in STICK}) == pytest.approx(STICK_SIZE)


def test_body_size_is_the_median_over_frames_of_the_tracked_ones():
    # frames 1 and 2 are the figure, frame 0 three times as big, frame 3 lost
    assert body_size(stick([3.0, 1.0, 1.0, np.nan]), {p: p for p in STICK}) == pytest.approx(STICK_SIZE)


def test_body_size_of_a_long_take_is_still_the_median():
    factors = np.ones(20_001)
    factors[::7] = 3.0
    assert body_size(stick(factors), {p: p for p in STICK}) == pytest.approx(STICK_SIZE)


def test_body_size_uses_the_legs_it_has():
    mapping = {p: p for p in STICK if p != "knee_r"}
    assert body_size(stick([1.0]), mapping) == pytest.approx(0.9 + 0.7)


def test_a_joint_never_tracked_adds_no_length():
    motion = stick([1.0, 1.0])
    positions = motion.positions.copy()
    positions[:, list(STICK).index("head")] = np.nan
    lost = Motion(positions, motion.names, motion.parents, motion.fps)
    assert body_size(lost, {p: p for p in STICK}) == pytest.approx((0.9 + 0.8) / 2)


@pytest.mark.parametrize("mapping", [{p: p for p in STICK if p != "head"},
                                     {p: p for p in STICK if p != "pelvis"},
                                     {p: p for p in STICK if not p.endswith("_l") and p != "knee_r"},
                                     {p: "pelvis" for p in STICK}])
def test_body_size_without_legs_trunk_or_length_is_the_bone_chains(mapping):
    motion = stick([1.0])
    assert body_size(motion, mapping) == pytest.approx(motion.body_height())
