"""Reading a bone's side and stem from its name, and mapping body points by names alone.

Small hand-made rigs: each case puts a decoy where a plausible slip in the name rules or in
the hierarchy rule would pick it, so the right bone wins only if the rule holds.
"""

import pytest

from core.skeleton import map_body_points, map_by_names, parse_bone_name


@pytest.fixture(autouse=True)
def fresh_names():
    """Each test reads its names afresh, not from the cache of earlier tests' results."""
    parse_bone_name.cache_clear()


@pytest.mark.parametrize("name, expected", [
    ("mixamorig:LeftForeArm", ("l", "forearm")),  # a namespace goes
    ("Armature|RightUpLeg", ("r", "upleg")),  # so does an FBX path
    ("DEF-ORG-shin.L", ("l", "shin")),  # prefixes go, one after the other
    ("J_Bip_L_UpperArm", ("l", "upperarm")),
    ("Bip01 R Thigh", ("r", "thigh")),
    ("Bip01_R_Toe0", ("r", "toe")),  # a trailing number goes from the stem
    ("DEF-shin.R.001", ("r", "shin")),
    ("KneeLeft", ("l", "knee")),  # a side written at the end
    ("HipRight", ("r", "hip")),
    ("Skeleton_LThigh", ("l", "thigh")),  # a side letter before a capital
    ("RShoulder", ("r", "shoulder")),
    ("Left_Arm", ("l", "arm")),
    ("Cuisse_G", ("l", "cuisse")),  # French gauche / droite
    ("Genou_D", ("r", "genou")),
    ("Muslo_Izq", ("l", "muslo")),  # Spanish
    ("Rodilla_Der", ("r", "rodilla")),
    ("Oberschenkel_Rechts", ("r", "oberschenkel")),  # German
    ("左腕", ("l", "")),  # MMD: the kanji gives the side
    ("右ひざ", ("r", "")),
    ("lhumerus", ("l", "humerus")),  # ASF: a side letter glued to a limb stem
    ("rtibia", ("r", "tibia")),
    ("lowerback", ("", "lowerback")),  # but not to a stem that is no limb
    ("root", ("", "root")),
    ("Upper-Chest", ("", "upperchest")),  # separators and case do not count
])
def test_a_bone_name_gives_its_side_and_stem(name, expected):
    assert parse_bone_name(name) == expected


def test_a_name_that_is_only_a_prefix_keeps_it_as_its_stem():
    assert parse_bone_name("DEF-") == ("", "def")
    assert parse_bone_name("ORG_") == ("", "org")


def test_a_side_with_only_a_number_left_keeps_the_number():
    assert parse_bone_name("L_01") == ("l", "01")
    assert parse_bone_name("R.002") == ("r", "002")


# pelvis, then a left leg; extra bones are added per test
LEG = (["pelvis", "thigh_l", "calf_l", "foot_l"], [-1, 0, 1, 2])


def test_a_point_keeps_the_first_synonym_the_rig_has():
    # "hips" comes before "root" in the pelvis's synonyms, whatever the order of the bones
    names, parents = ["root", "Hips", "Spine"], [-1, 0, 1]
    assert map_by_names(names, parents) == {"pelvis": 1, "spine": 2}


def test_a_bone_already_taken_is_not_taken_again():
    # "spine" is both the pelvis's last synonym and a spine synonym: one bone is one point
    names, parents = ["spine", "root_helper"], [-1, 0]
    assert map_by_names(names, parents) == {"pelvis": 0}


def test_a_fixed_point_is_kept_and_its_bone_not_reused():
    names, parents = LEG
    found = map_by_names(names, parents, {"hip_l": 2})
    assert found["hip_l"] == 2
    assert "knee_l" not in found or found["knee_l"] != 2
    assert found["foot_l"] == 3  # below the fixed hip


def test_a_bone_taken_by_one_point_leaves_the_next_synonym_to_the_next_point():
    # Spine2 is the spine's last synonym and an early one of the chest's: the chest takes Spine3
    names, parents = ["Hips", "Spine2", "Spine3", "Neck", "Head"], [-1, 0, 1, 2, 3]
    assert map_by_names(names, parents) == {"pelvis": 0, "spine": 1, "chest": 2, "neck": 3, "head": 4}


def test_among_equal_names_the_bone_nearest_the_root_wins():
    # two pelvis bones: the one listed first hangs from a prop root, the other is a root itself
    names, parents = ["prop", "hips_helper", "hips"], [-1, 0, -1]
    names[1] = "Hips"
    assert map_by_names(names, parents)["pelvis"] == 2
    # and deeper never beats shallower, listed first or not
    names, parents = ["prop", "a", "Hips", "hips"], [-1, 0, 1, 0]
    assert map_by_names(names, parents)["pelvis"] == 3


def test_a_limb_point_must_lie_below_the_point_above_it_even_past_a_missing_one():
    # no elbow name: the hand must still hang from the shoulder, not from the other chain
    names = ["pelvis", "prop", "hand.L", "upperarm_l", "bone", "hand_l"]
    parents = [-1, 0, 1, 0, 3, 4]
    found = map_by_names(names, parents)
    assert found["shoulder_l"] == 3 and found["hand_l"] == 5 and "elbow_l" not in found


def test_a_limb_point_below_nothing_is_free_when_the_point_above_is_missing():
    # no thigh: the shin is taken wherever it hangs, and the foot must hang from it
    names = ["pelvis", "foot_l", "calf_l", "foot.L"]
    parents = [-1, 0, 0, 2]
    found = map_by_names(names, parents)
    assert found["knee_l"] == 2 and found["foot_l"] == 3


def test_each_side_takes_its_own_bones():
    names = ["pelvis", "thigh_r", "calf_r", "thigh_l", "calf_l", "upperarm_l", "forearm_l", "upperarm_r"]
    parents = [-1, 0, 1, 0, 3, 0, 5, 0]
    found = map_by_names(names, parents)
    assert (found["hip_l"], found["knee_l"], found["hip_r"], found["knee_r"]) == (3, 4, 1, 2)
    assert (found["shoulder_l"], found["elbow_l"], found["shoulder_r"]) == (5, 6, 7)
    assert "elbow_r" not in found


def test_a_toe_stem_that_names_the_foot_serves_the_toe_only_below_the_foot():
    # SMPL: L_Ankle is the foot, L_Foot below it the toe
    names = ["Pelvis", "L_Hip", "L_Knee", "L_Ankle", "L_Foot"]
    found = map_body_points(names, [-1, 0, 1, 2, 3], required=())
    assert found["foot_l"] == "L_Ankle" and found["toe_l"] == "L_Foot"
