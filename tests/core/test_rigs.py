"""Any humanoid rig maps: one real clip and the synthetic performer renamed into 20 conventions.

Each convention renames the joints by their role (pelvis, hip, knee ...), drops the joints it
does not have and adds the bones its rigs carry (twist, IK, fingers, face, a root on the floor,
a duplicate ORG hierarchy). A T-pose or A-pose rest frame goes first, as Blender's rest would.
Every body point must land on the joint of its role (or one on top of it: a zero-length bone
has the same track), and every method must find the same key poses as with that truth given
by hand.
"""

import numpy as np
import pytest

from core.detectors import DETECTORS, detect
from core.motion import Motion
from core.skeleton import BODY_POINTS, map_motion
from core.synth import keypose_motion

SIDES = ("l", "r")
CMU = {"pelvis": "Hips", "hipjoint": "{S}HipJoint", "hip": "{Side}Hip", "knee": "{Side}Knee",
       "ankle": "{Side}Ankle", "toe": "{Side}Toe", "spine0": "lowerback", "spine1": "Chest",
       "spine2": "Chest2", "neck0": "lowerneck", "neck": "Neck", "head": "Head",
       "collar": "{Side}Collar", "shoulder": "{Side}Shoulder", "elbow": "{Side}Elbow",
       "wrist": "{Side}Wrist", "hand": "{s}hand", "fingers": "{S}Fingers", "thumb": "{S}Thumb"}
SYNTH = {"pelvis": "Hips", "hip": "{Side}Hip", "knee": "{Side}Knee", "ankle": "{Side}Ankle",
         "toe": "{Side}Toe", "spine1": "Spine", "spine2": "Chest", "neck": "Neck", "head": "Head",
         "shoulder": "{Side}Shoulder", "elbow": "{Side}Elbow", "wrist": "{Side}Wrist"}
TRUTH = {"pelvis": "pelvis", "neck": "neck", "head": "head", "hip": "hip", "knee": "knee",
         "foot": "ankle", "toe": "toe", "shoulder": "shoulder", "elbow": "elbow", "hand": "wrist"}
TWISTS = [("mid", "{S}UpperTwist", "shoulder", "elbow"), ("mid", "{S}ForeTwist", "elbow", "wrist")]

# role -> name; {S}/{Side}/{s}/{side} are L/Left/l/left or R/Right/r/right; None: no such joint
CONVENTIONS = {
    "mixamo": ({"pelvis": "mixamorig:Hips", "hip": "mixamorig:{Side}UpLeg", "knee": "mixamorig:{Side}Leg",
                "ankle": "mixamorig:{Side}Foot", "toe": "mixamorig:{Side}ToeBase", "spine0": "mixamorig:Spine",
                "spine1": "mixamorig:Spine1", "spine2": "mixamorig:Spine2", "neck": "mixamorig:Neck",
                "head": "mixamorig:Head", "collar": "mixamorig:{Side}Shoulder", "shoulder": "mixamorig:{Side}Arm",
                "elbow": "mixamorig:{Side}ForeArm", "wrist": "mixamorig:{Side}Hand"},
               [("fingers", "mixamorig:{Side}Hand", 5), ("leaf", "mixamorig:HeadTop_End", "head", (0, 0, .18))]),
    "poser": ({"pelvis": "hip", "spine0": "abdomen", "spine2": "chest", "neck": "neck", "head": "head",
               "hip": "{s}Thigh", "knee": "{s}Shin", "ankle": "{s}Foot", "collar": "{s}Collar",
               "shoulder": "{s}Shldr", "elbow": "{s}ForeArm", "wrist": "{s}Hand"}, []),
    "second_life": ({"pelvis": "mPelvis", "spine1": "mTorso", "spine2": "mChest", "neck": "mNeck", "head": "mHead",
                     "hip": "mHip{Side}", "knee": "mKnee{Side}", "ankle": "mAnkle{Side}", "collar": "mCollar{Side}",
                     "shoulder": "mShoulder{Side}", "elbow": "mElbow{Side}", "wrist": "mWrist{Side}"}, []),
    "daz_genesis8": ({"pelvis": "hip", "hip": "{s}ThighBend", "knee": "{s}Shin", "ankle": "{s}Foot",
                      "toe": "{s}Toe", "spine0": "abdomenLower", "spine1": "abdomenUpper", "spine2": "chestUpper",
                      "neck": "neckLower", "head": "head", "collar": "{s}Collar",
                      "shoulder": "{s}ShldrBend", "elbow": "{s}ForearmBend", "wrist": "{s}Hand"},
                     [("mid", "neckUpper", "neck", "head"), ("mid", "{s}ShldrTwist", "shoulder", "elbow"),
                      ("mid", "{s}ForearmTwist", "elbow", "wrist"),
                      ("mid", "{s}ThighTwist", "hip", "knee"), ("fingers", "{s}Carpal", 4),
                      ("leaf", "{s}Eye", "head", (0.03, -0.08, 0.06)), ("leaf", "lowerJaw", "head", (0, -0.05, 0))]),
    "mmd": ({"pelvis": "下半身", "spine1": "上半身", "spine2": "上半身2", "neck": "首", "head": "頭",
             "hip": "{jp}足", "knee": "{jp}ひざ", "ankle": "{jp}足首", "toe": "{jp}つま先", "collar": "{jp}肩",
             "shoulder": "{jp}腕", "elbow": "{jp}ひじ", "wrist": "{jp}手首"},
            [("root", "センター"), ("mid", "{jp}腕捩", "shoulder", "elbow"), ("copy", "{jp}足ＩＫ", "ankle"),
             ("fingers", "{jp}指", 5)]),
    "vroid": ({"pelvis": "J_Bip_C_Hips", "spine1": "J_Bip_C_Spine", "spine2": "J_Bip_C_UpperChest",
               "neck": "J_Bip_C_Neck", "head": "J_Bip_C_Head", "hip": "J_Bip_{S}_UpperLeg",
               "knee": "J_Bip_{S}_LowerLeg", "ankle": "J_Bip_{S}_Foot", "toe": "J_Bip_{S}_ToeBase",
               "collar": "J_Bip_{S}_Shoulder", "shoulder": "J_Bip_{S}_UpperArm", "elbow": "J_Bip_{S}_LowerArm",
               "wrist": "J_Bip_{S}_Hand"},
              [("fingers", "J_Bip_{S}_Index", 5), ("leaf", "J_Adj_{S}_FaceEye", "head", (0.03, -0.08, 0.06)),
               ("leaf", "J_Sec_{S}_Bust1", "spine2", (0.1, -0.1, -0.05))]),
    "xsens_mvn": ({"pelvis": "Pelvis", "spine0": "L5", "spine1": "L3", "spine2": "T8", "neck": "Neck",
                   "head": "Head", "hip": "{Side}UpperLeg", "knee": "{Side}LowerLeg", "ankle": "{Side}Foot",
                   "toe": "{Side}Toe", "collar": "{Side}Shoulder", "shoulder": "{Side}UpperArm",
                   "elbow": "{Side}ForeArm", "wrist": "{Side}Hand"}, [("mid", "T12", "spine1", "spine2")]),
    "unreal": ({"pelvis": "pelvis", "hip": "thigh_{s}", "knee": "calf_{s}", "ankle": "foot_{s}", "toe": "ball_{s}",
                "spine0": "spine_01", "spine1": "spine_02", "spine2": "spine_03", "neck": "neck_01", "head": "head",
                "collar": "clavicle_{s}", "shoulder": "upperarm_{s}", "elbow": "lowerarm_{s}", "wrist": "hand_{s}"},
               [("root", "root"), ("midleaf", "upperarm_twist_01_{s}", "shoulder", "elbow"),
                ("midleaf", "lowerarm_twist_01_{s}", "elbow", "wrist"),
                ("midleaf", "thigh_twist_01_{s}", "hip", "knee"),
                ("ik", "ik_foot_root", "ik_foot_{s}", "ankle"), ("ik", "ik_hand_root", "ik_hand_{s}", "wrist"),
                ("fingers", "index_0{s}", 5)]),
    "rigify": ({"pelvis": "DEF-spine", "hip": "DEF-thigh.{S}", "knee": "DEF-shin.{S}", "ankle": "DEF-foot.{S}",
                "toe": "DEF-toe.{S}", "spine1": "DEF-spine.001", "spine2": "DEF-spine.003", "neck": "DEF-spine.004",
                "head": "DEF-spine.006", "collar": "DEF-shoulder.{S}", "shoulder": "DEF-upper_arm.{S}",
                "elbow": "DEF-forearm.{S}", "wrist": "DEF-hand.{S}"},
               [("mid", "DEF-spine.002", "spine1", "spine2"), ("mid", "DEF-spine.005", "neck", "head"),
                ("mid", "DEF-upper_arm.{S}.001", "shoulder", "elbow"), ("mid", "DEF-forearm.{S}.001", "elbow", "wrist"),
                ("root", "root"), ("duplicate", "ORG-")]),
    "max_biped": ({"pelvis": "Bip01 Pelvis", "spine0": "Bip01 Spine", "spine1": "Bip01 Spine1",
                   "spine2": "Bip01 Spine2", "neck": "Bip01 Neck", "head": "Bip01 Head", "hip": "Bip01 {S} Thigh",
                   "knee": "Bip01 {S} Calf", "ankle": "Bip01 {S} Foot", "toe": "Bip01 {S} Toe0",
                   "collar": "Bip01 {S} Clavicle", "shoulder": "Bip01 {S} UpperArm", "elbow": "Bip01 {S} Forearm",
                   "wrist": "Bip01 {S} Hand"}, [("root", "Bip01"), ("fingers", "Bip01 {S} Finger", 5),
                                                ("reparent", "hip", "spine0")]),
    "smpl": ({"pelvis": "Pelvis", "hip": "{S}_Hip", "knee": "{S}_Knee", "ankle": "{S}_Ankle", "toe": "{S}_Foot",
              "spine0": "Spine1", "spine1": "Spine2", "spine2": "Spine3", "neck": "Neck", "head": "Head",
              "collar": "{S}_Collar", "shoulder": "{S}_Shoulder", "elbow": "{S}_Elbow", "wrist": "{S}_Wrist",
              "fingers": "{S}_Hand"}, []),
    "smplx": ({"pelvis": "pelvis", "hip": "{side}_hip", "knee": "{side}_knee", "ankle": "{side}_ankle",
               "toe": "{side}_foot", "spine0": "spine1", "spine1": "spine2", "spine2": "spine3", "neck": "neck",
               "head": "head", "collar": "{side}_collar", "shoulder": "{side}_shoulder", "elbow": "{side}_elbow",
               "wrist": "{side}_wrist"}, [("fingers", "{side}_index", 5), ("leaf", "jaw", "head", (0, -0.05, -0.03)),
                                           ("leaf", "{side}_eye_smplhf", "head", (0.03, -0.08, 0.06))]),
    "optitrack": ({"pelvis": "Skeleton_Hip", "spine1": "Skeleton_Ab", "spine2": "Skeleton_Chest",
                   "neck": "Skeleton_Neck", "head": "Skeleton_Head", "hip": "Skeleton_{S}Thigh",
                   "knee": "Skeleton_{S}Shin", "ankle": "Skeleton_{S}Foot", "toe": "Skeleton_{S}Toe",
                   "collar": "Skeleton_{S}Shoulder", "shoulder": "Skeleton_{S}UArm", "elbow": "Skeleton_{S}FArm",
                   "wrist": "Skeleton_{S}Hand"}, []),
    "vicon_blade": ({"pelvis": "Hips", "hip": "{Side}UpLeg", "knee": "{Side}Leg", "ankle": "{Side}Foot",
                     "toe": "{Side}ToeBase", "spine0": "Spine", "spine1": "Spine1", "spine2": "Spine2",
                     "neck": "Neck", "head": "Head", "collar": "{Side}Shoulder", "shoulder": "{Side}Arm",
                     "elbow": "{Side}ForeArm", "wrist": "{Side}Hand"}, [("fingers", "{Side}HandIndex", 3)]),
    "vicon_iq": ({"pelvis": "Root", "spine0": "LowerBack", "spine1": "Spine", "spine2": "Chest", "neck": "Neck",
                  "head": "Head", "hip": "{Side}UpLeg", "knee": "{Side}Knee",
                  "ankle": "{Side}Ankle",
                  "toe": "{Side}Toes", "collar": "{Side}Collar", "shoulder": "{Side}UpArm",
                  "elbow": "{Side}LowArm", "wrist": "{Side}Wrist"}, []),
    "kinect_v2": ({"pelvis": "SpineBase", "spine1": "SpineMid", "spine2": "SpineShoulder", "neck": "Neck",
                   "head": "Head", "hip": "Hip{Side}", "knee": "Knee{Side}", "ankle": "Ankle{Side}",
                   "toe": "Foot{Side}", "shoulder": "Shoulder{Side}", "elbow": "Elbow{Side}",
                   "wrist": "Wrist{Side}", "hand": "Hand{Side}", "fingers": "HandTip{Side}",
                   "thumb": "Thumb{Side}"}, []),
    "perception_neuron": ({"pelvis": "Hips", "hip": "{Side}UpLeg", "knee": "{Side}Leg", "ankle": "{Side}Foot",
                           "spine0": "Spine", "spine1": "Spine1", "spine2": "Spine3", "neck": "Neck", "head": "Head",
                           "collar": "{Side}Shoulder", "shoulder": "{Side}Arm", "elbow": "{Side}ForeArm",
                           "wrist": "{Side}Hand"}, [("mid", "Spine2", "spine1", "spine2"),
                                                    ("fingers", "{Side}HandThumb", 5)]),
    "metarig": ({"pelvis": "spine", "hip": "thigh.{S}", "knee": "shin.{S}", "ankle": "foot.{S}", "toe": "toe.{S}",
                 "spine1": "spine.001", "spine2": "spine.003", "neck": "spine.004", "head": "spine.006",
                 "collar": "shoulder.{S}", "shoulder": "upper_arm.{S}", "elbow": "forearm.{S}", "wrist": "hand.{S}"},
                [("mid", "spine.002", "spine1", "spine2"), ("mid", "spine.005", "neck", "head"),
                 ("leaf", "pelvis.{S}", "pelvis", (0.1, -0.05, 0.1)), ("leaf", "breast.{S}", "spine2", (0.1, -0.1, 0)),
                 ("fingers", "f_index.01.{S}", 4), ("leaf", "heel.02.{S}", "ankle", (0, 0.05, -0.05))]),
    "character_creator": ({"pelvis": "CC_Base_Hip", "hip": "CC_Base_{S}_Thigh", "knee": "CC_Base_{S}_Calf",
                           "ankle": "CC_Base_{S}_Foot", "toe": "CC_Base_{S}_ToeBase", "spine0": "CC_Base_Waist",
                           "spine1": "CC_Base_Spine01", "spine2": "CC_Base_Spine02", "neck": "CC_Base_NeckTwist01",
                           "head": "CC_Base_Head", "collar": "CC_Base_{S}_Clavicle", "shoulder": "CC_Base_{S}_Upperarm",
                           "elbow": "CC_Base_{S}_Forearm", "wrist": "CC_Base_{S}_Hand"},
                          [("root", "CC_Base_BoneRoot"),
                           ("midleaf", "CC_Base_{S}_UpperarmTwist01", "shoulder", "elbow"),
                           ("fingers", "CC_Base_{S}_Mid", 5), ("leaf", "CC_Base_JawRoot", "head", (0, -0.05, -0.02))]),
    "anonymous": ({}, []),
    "french": ({"pelvis": "Bassin", "spine1": "Colonne", "spine2": "Poitrine", "neck": "Cou", "head": "Tete",
                "hip": "Cuisse_{fr}", "knee": "Genou_{fr}", "ankle": "Cheville_{fr}", "toe": "Orteil_{fr}",
                "collar": "Clavicule_{fr}", "shoulder": "Bras_{fr}", "elbow": "Coude_{fr}",
                "wrist": "Poignet_{fr}"}, []),
    "spanish": ({"pelvis": "Pelvis", "spine1": "Columna", "spine2": "Pecho", "neck": "Cuello", "head": "Cabeza",
                 "hip": "Muslo_{es}", "knee": "Rodilla_{es}", "ankle": "Tobillo_{es}", "toe": "Dedos_{es}",
                 "shoulder": "Brazo_{es}", "elbow": "Codo_{es}", "wrist": "Muneca_{es}"}, []),
    "german": ({"pelvis": "Becken", "spine1": "Wirbelsaeule", "spine2": "Brust", "neck": "Hals", "head": "Kopf",
                "hip": "Oberschenkel_{S}", "knee": "Knie_{S}", "ankle": "Knoechel_{S}", "toe": "Zehen_{S}",
                "shoulder": "Oberarm_{S}", "elbow": "Ellbogen_{S}", "wrist": "Handgelenk_{S}"}, []),
}
SIDE_TOKENS = {"l": dict(S="L", Side="Left", s="l", side="left", jp="左", fr="G", es="Izq"),
               "r": dict(S="R", Side="Right", s="r", side="right", jp="右", fr="D", es="Der")}
# rest directions (+X the body's left, -Y forwards, Z up) by role; arms by rest pose
REST = {"hipjoint": (1, 0, -0.3), "hip": (1, 0, -0.6), "knee": (0, 0, -1), "ankle": (0, 0, -1),
        "toe": (0, -1, -0.4), "collar": (1, 0, 0.3), "shoulder": (1, 0, 0.2)}
ARMS = {"T": (1, 0, 0), "A": (0.7, 0, -0.7)}


def base_roles(motion, roles):
    """{role or role_side: joint index} of a base motion named by `roles`."""
    out = {}
    for role, template in roles.items():
        for side in (SIDES if "{" in template else ("",)):
            name = template.format(**SIDE_TOKENS[side]) if side else template
            if name in motion.names:
                out[f"{role}_{side}" if side else role] = motion.index(name)
    return out


def rest_frame(motion, roles, arms):
    """A T- or A-pose of the motion's skeleton: its bone lengths along the rest directions."""
    pos = np.zeros((motion.n_joints, 3))
    role_of = {j: r for r, j in roles.items()}
    pos[0] = (0.0, 0.0, 1.0)
    for j, p in enumerate(motion.parents):
        if p < 0:
            continue
        length = np.median(np.linalg.norm(motion.positions[:, j] - motion.positions[:, p], axis=1))
        role, _, side = role_of.get(j, "").partition("_")
        while not role and p >= 0:  # an unnamed joint follows the limb it hangs from
            role, _, side = role_of.get(p, "spine_").partition("_")
            p = motion.parents[p]
        d = np.array(REST.get(role, ARMS[arms] if role in ("elbow", "wrist", "hand", "fingers", "thumb")
                              else (0, 0, 1)), dtype=float)
        d[0] *= -1 if side == "r" else 1
        pos[j] = pos[motion.parents[j]] + length * d / np.linalg.norm(d)
    return pos


def build(motion, base, convention, rest="T"):
    """(renamed Motion, {body point: index} truth) of `motion` (named by `base`) in `convention`."""
    names, extras = CONVENTIONS[convention]
    roles = base_roles(motion, base)
    frames = np.concatenate([rest_frame(motion, roles, rest)[None], motion.positions])
    joints = []  # (name, parent key, track); keys are original indices or new names
    kept = {}
    for j in range(motion.n_joints):
        role, _, side = next((r for r, i in roles.items() if i == j), "").partition("_")
        template = names.get(role) if names else f"Bone.{j:03d}"
        if role and names and template is None or (names and not role):
            continue
        name = template.format(**SIDE_TOKENS[side]) if side else template
        kept[j] = name
    parent_of = {}
    for j in kept:
        p = motion.parents[j]
        while p >= 0 and p not in kept:
            p = motion.parents[p]
        parent_of[kept[j]] = kept.get(p)
        joints.append([kept[j], frames[:, j]])
    by_role = {r: kept[i] for r, i in roles.items() if i in kept}
    add_extras(joints, parent_of, by_role, extras, frames)
    order = topological([n for n, _ in joints], parent_of)
    track = dict((n, t) for n, t in joints)
    renamed = Motion(np.stack([track[n] for n in order], axis=1), order,
                     [order.index(parent_of[n]) if parent_of[n] else -1 for n in order], motion.fps, convention)
    truth = {}
    for point in BODY_POINTS:
        kind, _, side = point.partition("_")
        role = TRUTH.get(kind)
        key = f"{role}_{side}" if side else role
        if key in by_role:
            truth[point] = renamed.index(by_role[key])
    return renamed, truth


def add_extras(joints, parent_of, by_role, extras, frames):
    track = dict((n, t) for n, t in joints)

    def add(name, parent, positions):
        joints.append([name, positions])
        track[name], parent_of[name] = positions, parent

    for extra in extras:
        kind = extra[0]
        if kind == "root":
            pelvis = track[by_role["pelvis"]]
            add(extra[1], None, pelvis * (1, 1, 0))
            parent_of[by_role["pelvis"]] = extra[1]
            continue
        if kind == "duplicate":
            for name in [n for n, _ in joints if parent_of.get(n) or n == by_role["pelvis"]]:
                copy = extra[1] + name.split("-", 1)[-1]
                up = parent_of[name]
                add(copy, extra[1] + up.split("-", 1)[-1] if up and up.startswith("DEF") else up, track[name])
            continue
        if kind == "reparent":
            for side in SIDES if extra[2] in by_role else ():
                parent_of[by_role[f"{extra[1]}_{side}"]] = by_role[extra[2]]
            continue
        for side in (SIDES if "{" in extra[1] or kind in ("fingers", "ik") else ("",)):
            tok = SIDE_TOKENS[side] if side else {}

            def role(r, side=side):
                return by_role.get(f"{r}_{side}") or by_role[r]
            name = extra[1].format(**tok)
            if kind in ("mid", "midleaf"):
                a, b = role(extra[2]), role(extra[3])
                add(name, a, (track[a] + track[b]) / 2)
                if kind == "mid":
                    parent_of[b] = name
            elif kind == "leaf":
                offset = np.array(extra[3]) * (-1 if side == "r" else 1, 1, 1)
                add(name, role(extra[2]), track[role(extra[2])] + offset)
            elif kind == "copy":
                add(name, None if not parent_of else next(n for n, p in parent_of.items() if p is None),
                    track[role(extra[2])])
            elif kind == "ik":
                root = next(n for n, p in parent_of.items() if p is None)
                if extra[1] not in track:
                    add(extra[1], root, track[root])
                add(extra[2].format(**tok), extra[1], track[role(extra[3])])
            elif kind == "fingers":
                wrist = role("wrist")
                along = track[wrist] - track[role("elbow")]
                along /= np.linalg.norm(along, axis=-1, keepdims=True)
                for digit in range(extra[2]):
                    parent = wrist
                    spread = np.array([0.0, 0.02 * (digit - 2), 0.0])
                    for k in range(3):
                        finger = f"{name}{digit}_{k + 1}"
                        add(finger, parent, track[wrist] + along * (0.04 + 0.03 * k) + spread)
                        parent = finger


def topological(names, parent_of):
    out, placed = [], set()
    while len(out) < len(names):
        for n in names:
            if n not in placed and (parent_of[n] is None or parent_of[n] in placed):
                out.append(n)
                placed.add(n)
    return out


@pytest.fixture(scope="module")
def performer():
    return keypose_motion(seed=2, n_keyposes=3)[0]


def same_track(motion, a, b):
    return np.allclose(motion.positions[:, a], motion.positions[:, b], atol=1e-9)


def check_points(motion, truth):
    """Every point on the joint of its role; spine and chest on the trunk below the neck."""
    found = map_motion(motion, required=())
    spine, j = [], motion.parents[truth["neck"]]
    while j >= 0 and j != truth["pelvis"]:
        spine.append(j)
        j = motion.parents[j]
    spine = [truth["pelvis"]] + spine[::-1]  # pelvis up to below the neck
    for point, j in truth.items():
        got = motion.index(found.points[point])
        assert same_track(motion, got, j), (f"{motion.source}: {point} on {found.points[point]!r}, "
                                            f"not {motion.names[j]!r}")
    assert set(found.points) - set(truth) <= {"spine", "chest"}, f"{motion.source}: extra points"
    trunk = [motion.index(found.points[p]) for p in ("spine", "chest")]
    on = [next((k for k, s in enumerate(spine) if same_track(motion, t, s)), None) for t in trunk]
    assert None not in on, f"{motion.source}: spine/chest {[found.points[p] for p in ('spine', 'chest')]} off the spine"
    assert on[0] <= on[1], f"{motion.source}: the spine point is above the chest point"
    assert not any("names say" in w for w in found.warnings), found.warnings
    return found


@pytest.mark.parametrize("rest", ["T", "A"])
@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_every_convention_maps_every_point_to_its_joint(cmu_clip, performer, convention, rest):
    for motion, base in ((cmu_clip, CMU), (performer, SYNTH)):
        renamed, truth = build(motion, base, convention, rest)
        check_points(renamed, truth)


@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_every_method_finds_the_same_key_poses_as_with_the_true_joints(cmu_clip, convention):
    renamed, truth = build(cmu_clip.frames(0, 150), CMU, convention)
    truth_map = {p: renamed.names[j] for p, j in truth.items()}
    for method in DETECTORS:
        auto = detect(renamed, method)
        given = detect(renamed, method, body_map=truth_map)
        assert np.array_equal(auto.frames, given.frames), f"{convention}/{method}"
