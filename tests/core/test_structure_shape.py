"""`structure.find_body` from the skeleton's shape alone: no name helps.

The synthetic performer is renamed into every convention of test_rigs.py (its twist, IK,
finger, face and root bones, T- and A-pose rest first) and then stripped to `B0`, `B1` ...:
the truth is each role's joint by construction. Sides come out as 'a' and 'b'; which is the
left is `structure_names`' business, but one side must hold one arm and one leg.
"""

import numpy as np
import pytest

from core.errors import MappingError
from core.skeleton import _is_below
from core.structure import Skeleton, find_body
from core.synth import keypose_motion
from tests.core.test_rigs import CONVENTIONS, SYNTH, build, same_track

SHAPE_FRAMES = 16


@pytest.fixture(scope="module")
def performer():
    return keypose_motion(seed=2, n_keyposes=3)[0]


def shape_of(motion):
    """The frames `map_motion` reads the shape from."""
    return motion.positions[np.unique(np.linspace(0, motion.n_frames - 1, SHAPE_FRAMES).astype(int))]


def below(motion, joint, ancestor):
    return _is_below(motion.parents, joint, ancestor)


def check_body(motion, truth, positions=None):
    """find_body on bare names: every limb point on its role's joint, side a one body side."""
    names = [f"B{j}" for j in range(motion.n_joints)]
    body, _, up = find_body(names, motion.parents, shape_of(motion) if positions is None else positions)
    a = "l" if same_track(motion, body["hip_a"], truth["hip_l"]) else "r"
    side = {"a": a, "b": "r" if a == "l" else "l"}
    found = {}
    for point, j in body.items():
        kind, _, s = point.partition("_")
        found[f"{kind}_{side[s]}" if s else point] = j
    for point, j in truth.items():
        assert point in found, f"{motion.source}: no {point}"
        got = found[point]
        # the shape cannot tell a head from a head-top end or a jaw on it: the names do
        ok = same_track(motion, got, j) or point == "head" and below(motion, got, j)
        assert ok, f"{motion.source}: {point} on {motion.names[got]!r}, not {motion.names[j]!r}"
    assert set(found) - set(truth) <= {"spine", "chest"}
    trunk = [found["pelvis"]]
    while trunk[-1] != found["chest"]:
        trunk.append(next(c for c in range(motion.n_joints) if motion.parents[c] == trunk[-1]
                          and (c == found["chest"] or below(motion, found["chest"], c))))
    off = [j for j in trunk[1:] if not same_track(motion, j, found["pelvis"])]
    assert found["spine"] == off[0], f"{motion.source}: the spine is not the first trunk joint off the pelvis"
    assert below(motion, found["neck"] if "neck" in found else found["head"], found["chest"])
    return body, up


@pytest.mark.parametrize("rest", ["T", "A"])
@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_the_shape_alone_puts_every_point_on_its_joint(performer, convention, rest):
    check_body(*build(performer, SYNTH, convention, rest))


def test_a_rest_pose_alone_is_enough(performer):
    motion, truth = build(performer, SYNTH, "unreal", "T")
    check_body(motion, truth, motion.positions[0])  # (J, 3): one pose


def test_up_is_from_the_pelvis_to_the_chest_in_any_unit_or_axis(performer):
    motion, truth = build(performer, SYNTH, "mixamo", "A")
    turn = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # Z up to Y up
    _, up = check_body(motion, truth, 100 * shape_of(motion) @ turn.T)
    assert up == pytest.approx(turn @ (0, 0, 1), abs=0.1)


def test_an_arm_with_no_elbow_is_no_humanoid(performer):
    motion, truth = build(performer, SYNTH, "anonymous", "T")
    names = [f"B{j}" for j in range(motion.n_joints)]
    parents = list(motion.parents)
    pos = shape_of(motion)
    for side in ("l", "r"):  # the hand hangs from the shoulder, the elbow joint goes
        pos[:, truth[f"elbow_{side}"]] = pos[:, truth[f"shoulder_{side}"]]
    with pytest.raises(MappingError, match=r"not a humanoid: the arm from 'B\d+' has fewer than three joints") as e:
        find_body(names, parents, pos)
    assert e.value.missing == ("pelvis",)  # no humanoid: not even its pelvis


@pytest.mark.parametrize("n", [0, 4])
def test_fewer_than_five_bones_are_no_body(n):
    with pytest.raises(MappingError, match=f"not a humanoid: {n} bones, no body to map") as error:
        find_body([f"B{j}" for j in range(n)], [-1] + list(range(n - 1)) if n else [],
                  np.arange(3 * n, dtype=float).reshape(n, 3))
    assert error.value.missing == ("pelvis",)


def test_a_rig_of_coincident_joints_is_no_body():
    with pytest.raises(MappingError, match="not a humanoid: 6 bones, no body to map") as error:
        find_body([f"B{j}" for j in range(6)], [-1, 0, 1, 2, 3, 4], np.ones((6, 3)))
    assert error.value.missing == ("pelvis",)


def quadruped(prop=False):
    """(names, parents, points) of a spine along -y with a neck and head, a tail along +y and two
    legs down from each end of the spine; with `prop`, a stick of three joints listed first."""
    pts = [(0, 0, 1), (0, -0.5, 1), (0, -1, 1), (0, -1.3, 1.4), (0, -1.5, 1.5), (0, 0.5, 1), (0, 0.9, 1)]
    parents = [-1, 0, 1, 2, 3, 0, 5]
    for top, x in ((0, 0.2), (0, -0.2), (2, 0.2), (2, -0.2)):
        base, y = len(pts), pts[top][1]
        pts += [(x, y, 0.9), (x, y - 0.1, 0.5), (x, y, 0.1), (x, y - 0.1, 0)]
        parents += [top, base, base + 1, base + 2]
    names = ["hips"] + [f"B{j}" for j in range(1, len(pts))]
    if prop:
        names = ["prop", "prop1", "prop2"] + names
        parents = [-1, 0, 1] + [p + 3 if p >= 0 else -1 for p in parents]
        pts = [(2, 0, 0), (2, 0, 0.1), (2, 0, 0.2)] + pts
    return names, parents, np.array(pts, dtype=float)


@pytest.mark.parametrize("scale", [1.0, 0.1, 100.0])
@pytest.mark.parametrize("prop", [False, True])
def test_a_quadruped_is_described_by_its_chains(scale, prop):
    names, parents, pts = quadruped(prop)
    with pytest.raises(MappingError) as error:
        find_body(names, parents, scale * pts)
    assert error.value.missing == ("pelvis",)
    # from the hips: the spine (its longest path ends in a front foot), two hind legs down, the tail level
    assert str(error.value) == ("not a humanoid: 4 limb chains leave its biggest fork 'hips', 3 below it "
                                "and 1 above; a humanoid has two legs below a pelvis and two arms and a "
                                "head above it")


def test_bone_lengths_reach_and_longest_chains():
    # root at the origin; a 1 above it, b 2 above a; c 1 beside the root; d a second root
    pos = np.array([[(0, 0, 0), (0, 0, 1), (0, 0, 3), (1, 0, 0), (5, 0, 0)],
                    [(0, 0, 0), (0, 0, 1), (0, 0, 3), (1, 0, 0), (5, 0, 0)],
                    [(0, 0, 0), (0, 0, 5), (0, 0, 7), (1, 0, 0), (5, 0, 0)]], dtype=float)
    sk = Skeleton("root a b c d".split(), [-1, 0, 1, 0, -1], pos)
    assert sk.bone.tolist() == [0, 1, 2, 1, 0]  # the median over frames; a root has no bone
    assert sk.reach.tolist() == [3, 2, 0, 0, 0] and sk.size == 3
    assert [sk.branch(j) for j in range(5)] == [3, 3, 2, 1, 0]
    assert sk.path(0) == [0, 1, 2] and sk.path(3) == [3]
    assert sk.dist(0, 2) == 3  # in the first frame, the reference pose
    assert sk.children == [[1, 3], [2], [], [], []]


def test_a_longer_later_child_leads_the_chain_and_the_first_leads_a_tie():
    pos = np.array([(0, 0, 0), (1, 0, 0), (0, 2, 0), (0, 0, 1.5)], dtype=float)
    sk = Skeleton("r a b c".split(), [-1, 0, 0, 0], pos)
    assert sk.path(0) == [0, 2] and sk.size == 2
    tie = Skeleton("r a b c".split(), [-1, 0, 0, 0], [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)])
    assert tie.path(0) == [0, 1] and tie.size == 1


def test_bends_are_the_largest_angle_and_its_range_over_frames():
    def frame(deg):
        t = np.radians(deg)
        return [(0, 0, 0), (0, 0, 0.1), (0, 0.05 * np.sin(t), 0.1 + 0.05 * np.cos(t))]
    sk = Skeleton("a b c".split(), [-1, 0, 1], np.array([frame(30), frame(90), frame(50)]))
    assert sk.bend(0, 1, 2) == pytest.approx(90)
    assert sk.bend_range(0, 1, 2) == pytest.approx(60)
    straight = Skeleton("a b c".split(), [-1, 0, 1], np.array([frame(0), frame(180)]))
    assert straight.bend(0, 1, 2) == pytest.approx(180) and straight.bend_range(0, 1, 2) == pytest.approx(180)


def test_a_bone_folded_back_bends_180_degrees_not_nan():
    # a and b off the origin, c half way back from b to a (its cosine rounds just below -1)
    a, b = np.array([0.1, 0.2, 0.3]), np.array([0.77, 0.12, 0.35])
    sk = Skeleton("a b c".split(), [-1, 0, 1], [a, b, b - 0.5 * (b - a)])
    assert sk.bend(0, 1, 2) == pytest.approx(180)
    moved = Skeleton("a b c".split(), [-1, 0, 1], [[a, b, b + (b - a)], [a, b, b - 0.5 * (b - a)]])
    assert moved.bend(0, 1, 2) == pytest.approx(180) and moved.bend_range(0, 1, 2) == pytest.approx(180)


def test_helper_bones_are_told_by_their_names():
    names = ["upperarm_twist_01_l", "IK-hand", "ORG-spine", "thigh.L.roll", "hand_l", "Twister", "Shipment"]
    sk = Skeleton(names, [-1] * len(names), np.zeros((len(names), 3)))
    assert sk.helper == [True, True, True, True, False, False, False]


@pytest.mark.parametrize("scale", [1.0, 0.01, 100.0])
def test_branches_are_the_long_children_looking_through_a_fork_on_the_joint(scale):
    # j has: a finger (short), a long arm, and a zero-length bone that forks into two legs
    pts = {"j": (0, 0, 1), "finger": (0.02, 0, 1), "arm1": (0.5, 0, 1), "arm2": (1, 0, 1),
           "fork": (0, 0, 1), "leg1": (0.1, 0, 0.5), "leg1b": (0.1, 0, 0), "leg2": (-0.1, 0, 0.4),
           "leg2b": (-0.1, 0, 0)}
    parents = {"j": None, "finger": "j", "arm1": "j", "arm2": "arm1", "fork": "j", "leg1": "fork",
               "leg1b": "leg1", "leg2": "fork", "leg2b": "leg2"}
    names = list(pts)
    sk = Skeleton(names, [names.index(parents[n]) if parents[n] else -1 for n in names],
                  scale * np.array(list(pts.values())))
    assert [names[c] for c in sk.branches(0)] == ["leg1", "leg2", "arm1"]  # longest first


def test_of_two_identical_hierarchies_the_deforming_one_is_taken(performer):
    # Rigify carries DEF- and ORG- copies of every bone, on the same tracks: take the DEF- bones
    motion, _ = build(performer, SYNTH, "rigify", "T")
    body, _, _ = find_body(motion.names, motion.parents, shape_of(motion))
    assert all(motion.names[j].startswith("DEF-") for j in body.values()), body


def test_five_bones_are_described_not_refused_for_their_number():
    pts = np.array([(0, 0, 1), (0, 0, 1.5), (0.3, 0, 1.2), (-0.3, 0, 1.2), (0, 0, 0.3)], dtype=float)
    with pytest.raises(MappingError, match="not a humanoid: 4 limb chains leave its biggest fork 'B0', "
                       "1 below it and 3 above"):
        find_body([f"B{j}" for j in range(5)], [-1, 0, 0, 0, 0], pts)
