"""Motion, body-point mapping, metrics and the seed detector on synthetic motions."""

import numpy as np
import pytest

from core import synth
from core.detectors import DETECTORS, detect, local_maxima
from core.errors import MappingError, MotionError, ParameterError
from core.metrics import match, reconstruction_error_cm
from core.motion import Motion
from core.skeleton import BODY_POINTS, body_size, map_body_points, parse_bone_name

RIGS = {
    "asf": ("root lhipjoint lfemur ltibia lfoot ltoes rhipjoint rfemur rtibia rfoot rtoes lowerback upperback "
            "thorax lowerneck upperneck head lclavicle lhumerus lradius lwrist lhand rclavicle rhumerus rradius "
            "rwrist rhand"),
    "cgspeed": ("Hips LHipJoint LeftHip LeftKnee LeftAnkle LeftToe RHipJoint RightHip RightKnee RightAnkle "
                "RightToe lowerback Chest Chest2 lowerneck Neck Head LeftCollar LeftShoulder LeftElbow "
                "LeftWrist lhand RightCollar RightShoulder RightElbow RightWrist rhand"),
}
# the same tree for both naming lists above
TREE = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15, 14, 17, 18, 19, 20, 14, 22, 23, 24, 25]
# a generic humanoid tree for naming conventions: pelvis, spine, chest, neck, head, then
# per side: clavicle, upper arm, forearm, hand, thigh, shin, foot, toe
GENERIC = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 0, 9, 10, 11, 2, 13, 14, 15, 0, 17, 18, 19]
CONVENTIONS = {
    "mixamo": ["mixamorig:" + n for n in
               "Hips Spine Spine2 Neck Head LeftShoulder LeftArm LeftForeArm LeftHand LeftUpLeg LeftLeg "
               "LeftFoot LeftToeBase RightShoulder RightArm RightForeArm RightHand RightUpLeg RightLeg "
               "RightFoot RightToeBase".split()],
    "rigify": ("DEF-spine DEF-spine.001 DEF-spine.003 DEF-spine.004 DEF-spine.006 DEF-shoulder.L "
               "DEF-upper_arm.L DEF-forearm.L DEF-hand.L DEF-thigh.L DEF-shin.L DEF-foot.L DEF-toe.L "
               "DEF-shoulder.R DEF-upper_arm.R DEF-forearm.R DEF-hand.R DEF-thigh.R DEF-shin.R DEF-foot.R "
               "DEF-toe.R").split(),
    "unreal": ("pelvis spine_01 spine_03 neck_01 head clavicle_l upperarm_l lowerarm_l hand_l thigh_l calf_l "
               "foot_l ball_l clavicle_r upperarm_r lowerarm_r hand_r thigh_r calf_r foot_r ball_r").split(),
    "unity": ("Hips Spine Chest Neck Head LeftShoulder LeftUpperArm LeftLowerArm LeftHand LeftUpperLeg "
              "LeftLowerLeg LeftFoot LeftToes RightShoulder RightUpperArm RightLowerArm RightHand "
              "RightUpperLeg RightLowerLeg RightFoot RightToes").split(),
    "cc": ("CC_Base_Hip CC_Base_Spine01 CC_Base_Spine02 CC_Base_NeckTwist01 CC_Base_Head CC_Base_L_Clavicle "
           "CC_Base_L_Upperarm CC_Base_L_Forearm CC_Base_L_Hand CC_Base_L_Thigh CC_Base_L_Calf CC_Base_L_Foot "
           "CC_Base_L_ToeBase CC_Base_R_Clavicle CC_Base_R_Upperarm CC_Base_R_Forearm CC_Base_R_Hand "
           "CC_Base_R_Thigh CC_Base_R_Calf CC_Base_R_Foot CC_Base_R_ToeBase").split(),
    "daz": ("hip abdomenLower chestUpper neckLower head lCollar lShldrBend lForearmBend lHand lThighBend "
            "lShin lFoot lToe rCollar rShldrBend rForearmBend rHand rThighBend rShin rFoot rToe").split(),
    "smpl": ("Pelvis Spine1 Spine3 Neck Head L_Collar L_Shoulder L_Elbow L_Wrist L_Hip L_Knee L_Ankle L_Foot "
             "R_Collar R_Shoulder R_Elbow R_Wrist R_Hip R_Knee R_Ankle R_Foot").split(),
    "bip": ("Bip01_Pelvis Bip01_Spine Bip01_Spine2 Bip01_Neck Bip01_Head Bip01_L_Clavicle Bip01_L_UpperArm "
            "Bip01_L_Forearm Bip01_L_Hand Bip01_L_Thigh Bip01_L_Calf Bip01_L_Foot Bip01_L_Toe0 "
            "Bip01_R_Clavicle Bip01_R_UpperArm Bip01_R_Forearm Bip01_R_Hand Bip01_R_Thigh Bip01_R_Calf "
            "Bip01_R_Foot Bip01_R_Toe0").split(),
}
# the generic tree's joint index of each limb point, per side offset
EXPECTED = {"pelvis": 0, "head": 4, "shoulder_l": 6, "elbow_l": 7, "hand_l": 8, "hip_l": 9, "knee_l": 10,
            "foot_l": 11, "toe_l": 12, "shoulder_r": 14, "elbow_r": 15, "hand_r": 16, "hip_r": 17,
            "knee_r": 18, "foot_r": 19, "toe_r": 20}


def test_parse_bone_name_sides():
    assert parse_bone_name("mixamorig:LeftForeArm") == ("l", "forearm")
    assert parse_bone_name("DEF-shin.R.001") == ("r", "shin")
    assert parse_bone_name("lhumerus") == ("l", "humerus")
    assert parse_bone_name("lowerback") == ("", "lowerback")
    assert parse_bone_name("root") == ("", "root")


@pytest.mark.parametrize("name, parsed", [
    ("ROOT", ("", "root")), ("HIPS", ("", "hips")), ("Rib", ("", "rib")),  # an R or L that is no side
    ("RHand", ("r", "hand")), ("LHIPJOINT", ("l", "hipjoint")), ("LFOOT", ("l", "foot")),
    ("Rightarm", ("r", "arm")), ("leftupleg", ("l", "upleg")), ("rtibia", ("r", "tibia")),
    ("Leg", ("", "leg")), ("Lowerback", ("", "lowerback")), ("Rightpocket", ("", "rightpocket")),
])
def test_a_side_only_where_the_name_marks_one(name, parsed):
    assert parse_bone_name(name) == parsed


@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_mapping_of_common_rigs(convention):
    names = CONVENTIONS[convention]
    mapping = map_body_points(names, GENERIC)
    for point, joint in EXPECTED.items():
        assert mapping[point] == names[joint], (convention, point)


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_mapping_of_mocap_rigs(rig):
    names = RIGS[rig].split()
    mapping = map_body_points(names, TREE)
    knees = {"asf": ("ltibia", "rtibia"), "cgspeed": ("LeftKnee", "RightKnee")}[rig]
    hands = {"asf": ("lwrist", "rwrist"), "cgspeed": ("LeftWrist", "RightWrist")}[rig]
    assert (mapping["knee_l"], mapping["knee_r"]) == knees
    assert (mapping["hand_l"], mapping["hand_r"]) == hands
    assert set(mapping) == set(BODY_POINTS)


def test_mapping_override_and_errors():
    names = CONVENTIONS["unreal"]
    mapping = map_body_points(names, GENERIC, overrides={"hand_l": "lowerarm_l"}, required=("hand_l",))
    assert mapping["hand_l"] == "lowerarm_l"
    with pytest.raises(MappingError, match="no bone named 'nope'"):
        map_body_points(names, GENERIC, overrides={"knee_l": "nope"})
    with pytest.raises(MappingError, match="knee_l"):
        map_body_points(["a", "b", "c"], [-1, 0, 1], required=("knee_l", "hand_r"))


def test_hierarchy_breaks_ties():
    # two bones that both look like a left shin: only the one below the left thigh is the knee
    names = ["pelvis", "thigh_l", "calf_l", "foot_l", "prop", "calf_l_helper"]
    parents = [-1, 0, 1, 2, 0, 4]
    names[5] = "calf.L"
    mapping = map_body_points(names, parents, required=("knee_l",))
    assert mapping["knee_l"] == "calf_l"


def test_motion_validation():
    with pytest.raises(MotionError):
        Motion(np.zeros((4, 2, 3)), ["a"], [-1], 30)
    with pytest.raises(MotionError, match="parent"):
        Motion(np.zeros((4, 2, 3)), ["a", "b"], [1, -1], 30)
    with pytest.raises(MotionError, match="frame rate"):
        Motion(np.zeros((4, 1, 3)), ["a"], [-1], 0)


def test_body_size_is_scale_covariant_and_near_height():
    motion, _ = synth.keypose_motion(seed=3)
    mapping = map_body_points(motion.names, motion.parents)
    size = body_size(motion, mapping)
    assert 1.2 < size < 2.0
    scaled = Motion(motion.positions * 100, motion.names, motion.parents, motion.fps)
    assert body_size(scaled, mapping) == pytest.approx(100 * size)


def test_local_maxima_plateau_counts_once():
    assert list(local_maxima([0, 1, 0, 2, 2, 2, 0, 1, 1])) == [1, 4]
    assert list(local_maxima([3, 2, 1])) == []


def test_match_is_one_to_one():
    m = match([10, 12, 55], [11, 40], tolerance=10)
    assert (m.hits, m.n_detected, m.n_truth) == (1, 3, 2)
    assert m.recall == 0.5 and m.precision == pytest.approx(1 / 3)
    # greedy must not steal the only detection of a later truth
    assert match([5, 14], [4, 6], tolerance=10).hits == 2
    assert match([], [5], 10).recall == 0.0


def test_reconstruction_error_cm():
    motion, _ = synth.keypose_motion(seed=0)
    moved = Motion(motion.positions + [0.01, 0, 0], motion.names, motion.parents, motion.fps)
    mean, peak = reconstruction_error_cm(motion, moved)
    assert mean == pytest.approx(1.0) and peak == pytest.approx(1.0)


def test_energy_finds_synthetic_key_poses():
    total = match([], [], 10)
    for seed in range(6):
        motion, truth = synth.keypose_motion(n_keyposes=8, seed=seed)
        total = total + match(detect(motion, "energy", tau=0.0).frames, truth, tolerance=10)
    assert total.recall >= 0.9


def test_energy_matches_the_paper_formula():
    """The curve is the paper's E(P_t) up to one constant factor, computed the slow way."""
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=5)
    kp = detect(motion, "energy", epsilon=0.1)
    from core.detectors.energy import pair_distances
    mapping = map_body_points(motion.names, motion.parents)
    f = pair_distances(motion, mapping)
    w = 12
    slow = np.array([sum(abs(sum(f[t, p] - f[u, p] for u in range(max(0, t - w), min(len(f), t + w + 1))))
                         for p in range(5)) for t in range(len(f))])
    factor = slow[100] / kp.curve[100]
    np.testing.assert_allclose(kp.curve * factor, slow, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", sorted(DETECTORS))
def test_contract_every_method(method):
    """Every registered method: sorted unique in-range frames, one score each, invariances."""
    motion, _ = synth.keypose_motion(n_keyposes=5, seed=7)
    kp = detect(motion, method)
    frames = np.asarray(kp.frames)
    assert frames.dtype.kind == "i" and np.all(np.diff(frames) > 0)
    assert frames.size == 0 or (frames[0] >= 0 and frames[-1] < motion.n_frames)
    assert kp.scores.shape == frames.shape and np.all(np.isfinite(kp.scores))
    assert kp.method == method and kp.n_frames == motion.n_frames
    assert set(kp.params) == {p.name for p in DETECTORS[method].params}
    if kp.curve is not None:
        assert kp.curve.shape == (motion.n_frames,)
    # scale (m -> cm) and translation change nothing
    moved = Motion(motion.positions * 100 + [3.0, -2.0, 0.5], motion.names, motion.parents, motion.fps)
    assert list(detect(moved, method).frames) == list(frames)
    with pytest.raises(ParameterError):
        detect(motion, method, no_such_parameter=1)


@pytest.mark.parametrize("method", sorted(DETECTORS))
def test_contract_frame_rate(method):
    """The same motion at 30 and 120 fps gives key poses at about the same times.

    The faithful methods add small maxima at one rate that the other smooths away, so the
    check is one way: most key poses of the sparser result are found in the denser one.
    """
    slow, truth_slow = synth.keypose_motion(n_keyposes=5, seed=4, fps=30)
    fast, truth_fast = synth.keypose_motion(n_keyposes=5, seed=4, fps=120)
    times_slow = detect(slow, method).frames / 30.0
    times_fast = detect(fast, method).frames / 120.0
    hits = match(np.round(times_slow * 120), np.round(times_fast * 120), tolerance=12)
    assert hits.hits >= 0.8 * min(len(times_slow), len(times_fast))


@pytest.mark.parametrize("method", sorted(DETECTORS))
def test_contract_bad_motions(method):
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=1)
    cls = DETECTORS[method]
    with pytest.raises(MotionError):
        detect(motion.frames(0, cls.min_frames - 1) if cls.min_frames > 1 else motion.frames(0, 0), method)
    bad = motion.positions.copy()
    bad[17, motion.index("LeftWrist" if cls.body_points else motion.names[0])] = np.nan
    with pytest.raises(MotionError, match="frame 17"):
        detect(Motion(bad, motion.names, motion.parents, motion.fps), method)
