"""The detectors' shared handling of body points and parameters: bones bridged over a point the
rig lacks, the errors and warnings of a rig that lacks points, and the one union of parameters the
command line, the batch job and the panel offer."""

import pytest

from core.detectors import DETECTORS
from core.detectors.base import Param, detect, given_params, param_help, params_by_name, usable_bones
from core.errors import MappingError, ParameterError
from core.motion import Motion
from core.synth import keypose_motion

MAPPED = {"a", "c", "x", "y", "chest", "head"}


@pytest.mark.parametrize("bones, mapping, expected", [
    # a bone to a point the rig lacks runs on to the end of the bone right after it
    ((("a", "b"), ("b", "c"), ("x", "y")), MAPPED, (("a", "c"), ("x", "y"))),
    # ... to the first onward bone whose end is mapped, wherever it is listed
    ((("a", "b"), ("x", "y"), ("b", "c")), MAPPED, (("a", "c"), ("x", "y"))),
    ((("a", "b"), ("b", "c"), ("b", "d")), MAPPED | {"d"}, (("a", "c"),)),
    # ... else to the point's stand-in (the trunk without a neck ends at the head), if mapped
    ((("chest", "neck"),), MAPPED, (("chest", "head"),)),
    ((("chest", "neck"),), {"chest"}, ()),
    # ... else it is left out, as is a bone from a point the rig lacks, and one that would fold back
    ((("c", "toe_l"), ("x", "y")), MAPPED, (("x", "y"),)),
    ((("b", "c"), ("x", "y")), MAPPED, (("x", "y"),)),
    ((("a", "b"), ("b", "a")), {"a"}, ()),
    # a bridge the list already has is not drawn twice
    ((("a", "b"), ("b", "c"), ("a", "d"), ("d", "c")), {"a", "c"}, (("a", "c"),)),
])
def test_bones_are_bridged_over_points_the_rig_lacks(bones, mapping, expected):
    assert usable_bones(bones, mapping) == expected


@pytest.fixture(scope="module")
def motion():
    return keypose_motion(n_keyposes=3, seed=5, fps=30)[0]


def test_a_rig_without_a_required_point_is_told_the_methods_that_need_none(motion):
    body_map = {"hand_l": "nowhere"}
    free = sorted(name for name, cls in DETECTORS.items() if not cls.body_points)
    assert free  # uniform at least
    with pytest.raises(MappingError) as raised:
        detect(motion, "semantic", body_map=body_map)
    message = str(raised.value)
    assert message.endswith("; or use a method that needs no body points: " + ", ".join(free))
    assert raised.value.missing  # what is missing stays readable for the panel


def without_joints(motion, dropped):
    """`motion` with the leaf joints `dropped` taken out of the rig."""
    keep = [j for j in range(motion.n_joints) if motion.names[j] not in dropped]
    assert all(motion.parents[j] in keep or motion.parents[j] < 0 for j in keep), "only leaves are dropped"
    return Motion(motion.positions[:, keep], [motion.names[j] for j in keep],
                  [keep.index(motion.parents[j]) if motion.parents[j] >= 0 else -1 for j in keep], motion.fps)


def test_a_rig_without_its_toes_is_warned_and_keeps_the_points_it_has(motion):
    full = detect(motion, "gong")
    toes = {p: j for p, j in full.body_points.items() if p.startswith("toe")}
    assert sorted(toes) == ["toe_l", "toe_r"] and not any("the rig has no" in w for w in full.warnings)
    result = detect(without_joints(motion, set(toes.values())), "gong")
    expected = ("the rig has no toe_l, toe_r: gong bridges or leaves out the bones they end "
                "(set them by hand to use them)")
    assert expected in result.warnings
    assert set(result.body_points) == set(full.body_points) - set(toes)
    assert result.evidence.keys() == result.body_points.keys()


def test_the_union_of_parameters_has_each_name_once_with_every_method_that_takes_it():
    union = params_by_name()
    assert list(union) == sorted(union)
    for name, owners in union.items():
        assert owners == [(cls.name, p) for cls in DETECTORS.values() for p in cls.params if p.name == name]
    assert set(union) == {p.name for cls in DETECTORS.values() for p in cls.params}


def test_a_shared_parameter_is_described_per_method_sorted_with_its_default_and_unit():
    owners = [("b", Param("x", 0.25, 0.0, 1.0, "s", "half-width")), ("a", Param("x", 2.0, 0.0, 5.0, "", "count"))]
    assert param_help(owners) == "a: count (default 2); b: half-width (default 0.25 s)"


def test_given_parameters_are_the_ones_set_and_are_checked_against_the_method():
    values = {"epsilon": 0.4}
    assert given_params("semantic", values.get) == {"epsilon": 0.4}
    assert given_params("semantic", {}.get) == {}
    taken_by_semantic = {p.name for p in DETECTORS["semantic"].params}
    other = next(name for name in params_by_name() if name not in taken_by_semantic)
    with pytest.raises(ParameterError, match=other):
        given_params("semantic", {other: 1.0}.get)
    with pytest.raises(ParameterError, match="epsilon"):
        given_params("semantic", {"epsilon": -1.0}.get)
