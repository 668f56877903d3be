"""Inside a limb: which joints are the shoulder, elbow and hand (hip, knee, foot), from the shape.

A stick humanoid (Z up, facing -Y, its left at +X) is built joint by joint and moved by
bending elbows and knees; options add the bones real rigs carry (collar and hip-joint bones,
twist bones, hand ends, fingers, a head-top end). The truth is each joint's role by
construction, and the names are bare (`B0`, `B1` ...): only the shape decides.
"""

import numpy as np
import pytest

from core.errors import MappingError
from core.skeleton import _is_below
from core.structure import Skeleton, find_body, limb_joints


def turn(axis, deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    x, y, z = np.eye(3)[axis] if isinstance(axis, int) else axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s * k + (1 - c) * k @ k


def humanoid(frames=12, collar=0.0, hipjoint=False, twist=None, hand_end=0.08, fingers=0, wrist_bend=0.0,
             head_top=True, knee_bend=70.0, elbow_bend=80.0, spine=True, face=False, trunk_stub=False,
             upper_arm=0.28, forearm=0.25, ponytail=0.0, cape=0.0, back_prop=False):
    """(names, parents, positions (F, J, 3), role of each joint) of a stick humanoid (lengths in
    metres: `collar`, `hand_end`, `cape` and the arm's; `twist` is where along the forearm it
    sits; `face` True for eyes and a jaw, "jaw" for a jaw alone)."""
    joints = []  # (role, parent role, rest position)

    def add(role, parent, pos):
        joints.append((role, parent, np.array(pos, dtype=float)))

    add("pelvis", None, (0, 0, 1.0))
    for s, x in (("l", 1), ("r", -1)):
        top = "pelvis"
        if hipjoint:
            add(f"hipjoint_{s}", "pelvis", (0.02 * x, 0, 0.97))
            top = f"hipjoint_{s}"
        add(f"hip_{s}", top, (0.1 * x, 0, 0.95))
        add(f"knee_{s}", f"hip_{s}", (0.1 * x, 0, 0.52))
        add(f"foot_{s}", f"knee_{s}", (0.1 * x, 0, 0.1))
        add(f"toe_{s}", f"foot_{s}", (0.1 * x, -0.12, 0.02))
    below_chest = "pelvis"
    if trunk_stub:  # a zero-length bone on the pelvis, up the trunk
        add("stub", "pelvis", (0, 0, 1.0))
        below_chest = "stub"
    if spine:
        add("spine", below_chest, (0, 0, 1.15))
        below_chest = "spine"
    add("chest", below_chest, (0, 0, 1.35))
    add("neck", "chest", (0, 0, 1.5))
    add("head", "neck", (0, 0, 1.6))
    if head_top:
        add("headtop", "head", (0, 0, 1.8))
    if ponytail:  # hair from the back of the head, hanging down `ponytail` metres
        add("hair1", "head", (0, 0.1, 1.65))
        add("hair2", "hair1", (0, 0.15, 1.65 - ponytail / 2))
        add("hair3", "hair2", (0, 0.15, 1.65 - ponytail))
    if face:
        for s, x in (("l", 1), ("r", -1)) if face is True else ():
            add(f"eye_{s}", "head", (0.03 * x, -0.08, 1.66))
        add("jaw", "head", (0, -0.03, 1.58))
        add("jawtip", "jaw", (0, -0.08, 1.53))
    for s, x in (("l", 1), ("r", -1)):
        top = "chest"
        if collar:
            add(f"collar_{s}", "chest", (0.02 * x, 0, 1.42))
            top = f"collar_{s}"
        add(f"shoulder_{s}", top, ((0.02 + collar if collar else 0.18) * x, 0, 1.42))
        root = joints[-1][2][0]
        add(f"elbow_{s}", f"shoulder_{s}", (root + upper_arm * x, 0, 1.42))
        up = f"elbow_{s}"
        if twist is not None:
            add(f"twist_{s}", up, (root + (upper_arm + forearm * twist) * x, 0, 1.42))
            up = f"twist_{s}"
        wrist = root + (upper_arm + forearm) * x
        add(f"hand_{s}", up, (wrist, 0, 1.42))
        if hand_end:
            add(f"handend_{s}", f"hand_{s}", (wrist + hand_end * x, 0, 1.42))
        for k in range(fingers):
            spread = 0.015 * (k - (fingers - 1) / 2)
            add(f"finger{k}_{s}", f"hand_{s}", (wrist + 0.03 * x, spread, 1.42))
            add(f"fingertip{k}_{s}", f"finger{k}_{s}", (wrist + 0.07 * x, spread, 1.42))
    for s, x in (("l", 1), ("r", -1)) if cape else ():  # two cloth chains from the chest, hanging
        add(f"cape1_{s}", "chest", (0.15 * x, 0.1, 1.4))
        add(f"cape2_{s}", f"cape1_{s}", (0.15 * x, 0.12, 1.4 - cape / 2))
        add(f"cape3_{s}", f"cape2_{s}", (0.15 * x, 0.14, 1.4 - cape))
    if back_prop:  # a sword on the back, rising from the chest, listed after the neck
        add("scabbard", "chest", (0.05, 0.1, 1.42))
        add("sword", "scabbard", (0.1, 0.12, 1.62))
    roles = [r for r, _, _ in joints]
    parents = [roles.index(p) if p else -1 for _, p, _ in joints]
    rest = np.array([p for _, _, p in joints])

    def below(j):
        return [c for c in range(len(roles)) if c != j and _is_below(parents, c, j)]

    out = []
    for f in range(frames):
        t = f / max(frames - 1, 1)
        pos = rest.copy()
        bends = []  # innermost first: each turns what hangs below its joint
        for s, x in (("l", 1), ("r", -1)):
            bends += [(f"hand_{s}", 2, -x * wrist_bend * t), (f"elbow_{s}", 2, -x * elbow_bend * t),
                      (f"shoulder_{s}", 1, x * 40 * np.sin(3 * t)), (f"knee_{s}", 0, knee_bend * t),
                      (f"hip_{s}", 0, -30 * np.sin(2 * t))]
        for role, axis, deg in bends:
            j = roles.index(role)
            moved = below(j)
            pos[moved] = (pos[moved] - pos[j]) @ turn(axis, deg).T + pos[j]
        out.append(pos)
    return [f"B{j}" for j in range(len(roles))], parents, np.array(out), roles


def body_roles(roles, body):
    """{point: role} of find_body's answer, side 'a' named for the side of its hip."""
    a = roles[body["hip_a"]][-1]
    side = {"a": a, "b": "r" if a == "l" else "l"}
    out = {}
    for point, j in body.items():
        kind, _, s = point.partition("_")
        out[f"{kind}_{side[s]}" if s else point] = roles[j]
    return out


LIMBS = {f"{p}_{s}": f"{p}_{s}" for s in "lr" for p in ("shoulder", "elbow", "hand", "hip", "knee", "foot", "toe")}


def check(names, parents, pos, roles):
    body, _, _ = find_body(names, parents, pos)
    found = body_roles(roles, body)
    assert {p: found.get(p) for p in LIMBS} == LIMBS
    assert (found["pelvis"], found["spine"], found["chest"], found["neck"]) == ("pelvis", "spine", "chest", "neck")
    assert found["head"] in ("head", "headtop")  # the shape cannot tell a head from its end: names do
    return found


@pytest.mark.parametrize("options", [
    {}, {"collar": 0.16}, {"hipjoint": True}, {"fingers": 5}, {"fingers": 3, "hand_end": False},
    {"twist": 0.5}, {"head_top": False}, {"collar": 0.16, "hipjoint": True, "twist": 0.5, "fingers": 4},
], ids=lambda o: "-".join(o) or "plain")
def test_a_stick_humanoid_maps_with_the_bones_rigs_carry(options):
    check(*humanoid(**options))


def test_a_twist_bone_near_the_wrist_is_not_the_wrist():
    # the twist never bends, so it is not a joint: by proportions alone it would pass for a wrist
    check(*humanoid(twist=0.94))


def test_a_wrist_held_straight_is_still_the_hand():
    check(*humanoid(twist=0.5))  # the hand bone ends the chain: the joint before it counts
    check(*humanoid(twist=0.5, fingers=5, hand_end=False))  # the fingers fork there
    check(*humanoid(twist=0.5, fingers=1, hand_end=0.05))  # so do a finger and a shorter hand bone


def test_a_bending_wrist_is_the_hand_not_the_twist_beside_it():
    check(*humanoid(twist=0.9, wrist_bend=40.0))


def test_in_a_rest_pose_alone_proportions_decide():
    names, parents, pos, roles = humanoid(collar=0.16, fingers=5)
    check(names, parents, pos[0], roles)


def test_limb_candidates_are_ranked_by_proportion_and_bend():
    names, parents, pos, roles = humanoid()
    sk = Skeleton(names, parents, pos)
    arm = limb_joints(sk, roles.index("chest"), roles.index("shoulder_l"), (1.27, 0.65, 0.55, 0.35))
    best = arm[0]
    assert [roles[j] for j in best[1:4]] == ["shoulder_l", "elbow_l", "hand_l"]
    assert roles[best[4]] == "handend_l"  # the joint after the hand
    assert best[5] == pytest.approx(0.53)  # upper arm plus forearm
    assert [c[0] for c in arm] == sorted(c[0] for c in arm)
    # every candidate is three joints down the chain, in order
    order = [roles.index(r) for r in ("shoulder_l", "elbow_l", "hand_l", "handend_l")]
    assert all(order.index(c[1]) < order.index(c[2]) < order.index(c[3]) for c in arm)


def test_a_limb_of_two_joints_has_no_candidates():
    names, parents, pos, roles = humanoid(hand_end=False)
    sk = Skeleton(names, parents, pos)
    assert limb_joints(sk, roles.index("elbow_l"), roles.index("hand_l"), (1.27, 0.65, 0.55, 0.35)) == []


def test_a_knee_folded_back_on_the_thigh_is_a_bend_not_a_gap():
    # the shin folds fully back: the angle is 180 degrees, not NaN
    names, parents, pos, roles = humanoid(knee_bend=180.0)
    sk = Skeleton(names, parents, pos)
    hip, knee, foot = (roles.index(r) for r in ("hip_l", "knee_l", "foot_l"))
    assert sk.bend(hip, knee, foot) == pytest.approx(180.0, abs=1e-6)
    assert sk.bend_range(hip, knee, foot) == pytest.approx(180.0, abs=1e-6)


def test_an_arm_too_short_for_the_legs_is_no_humanoid():
    names, parents, pos, roles = humanoid()
    pos = pos.copy()
    for s in "lr":  # arms a sixth of their length: legs over three times the arms
        shoulder = pos[:, roles.index(f"shoulder_{s}")]
        for r in ("elbow", "hand", "handend"):
            j = roles.index(f"{r}_{s}")
            pos[:, j] = shoulder + (pos[:, j] - shoulder) / 6
    with pytest.raises(MappingError, match="not a humanoid") as error:
        find_body(names, parents, pos)
    assert error.value.missing == ("pelvis",)


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_legs_of_different_lengths_are_no_pair(scale):
    names, parents, pos, roles = humanoid()
    pos = scale * pos
    hip = pos[:, roles.index("hip_r")]
    for r in ("knee", "foot", "toe"):  # the right leg 40 % longer
        j = roles.index(f"{r}_r")
        pos[:, j] = hip + (pos[:, j] - hip) * 1.4
    with pytest.raises(MappingError, match="not a humanoid"):
        find_body(names, parents, pos)


def test_the_head_is_where_the_face_bones_fork():
    names, parents, pos, roles = humanoid(face=True)
    assert check(names, parents, pos, roles)["head"] == "head"


def test_the_spine_is_the_first_trunk_joint_off_the_pelvis():
    assert check(*humanoid(trunk_stub=True))["spine"] == "spine"
    names, parents, pos, roles = humanoid(spine=False)  # pelvis straight to chest
    body, _, _ = find_body(names, parents, pos)
    assert roles[body["spine"]] == roles[body["chest"]] == "chest"


def test_the_shoulder_is_where_the_arm_leaves_the_body_width_not_the_collar():
    # a short upper arm behind a long collar: collar-to-elbow has an upper arm's proportions,
    # but a collar starts near the middle of the chest and a shoulder joint does not
    names, parents, pos, roles = humanoid(collar=0.1, upper_arm=0.25, forearm=0.27)
    check(names, parents, pos, roles)
    check(names, parents, pos[0], roles)


@pytest.mark.parametrize("scale", [1.0, 0.01])
@pytest.mark.parametrize("hair", [0.45, 1.2])  # shorter than an arm, or longer
def test_hair_hanging_from_the_head_leaves_the_head_found_by_its_first_step_up(hair, scale):
    names, parents, pos, roles = humanoid(ponytail=hair, face=True)
    assert check(names, parents, scale * pos, roles)["head"] == "head"


@pytest.mark.parametrize("offset", [(100.0, -50.0, 30.0), (0.0, 0.0, -20.0)])
@pytest.mark.parametrize("heading", [0.0, -45.0, 135.0])
def test_where_the_rig_stands_and_faces_does_not_matter(offset, heading):
    names, parents, pos, roles = humanoid(collar=0.16, face=True, fingers=5, hipjoint=True)
    assert check(names, parents, pos @ turn(2, heading).T + offset, roles)["head"] == "head"


def test_the_head_forks_into_a_head_top_and_a_jaw():
    names, parents, pos, roles = humanoid(face="jaw")
    assert check(names, parents, pos, roles)["head"] == "head"


def test_a_cape_from_the_chest_is_no_pair_of_arms():
    # two cloth chains, exactly symmetric like the arms and 0.8 of their length, hanging down
    check(*humanoid(cape=0.55))


def test_a_prop_rising_from_the_chest_is_not_the_head():
    names, parents, pos, roles = humanoid(back_prop=True, face=True)
    assert check(names, parents, pos, roles)["head"] == "head"
