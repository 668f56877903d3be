"""The reduction's bound and its bookkeeping (core/reduce.py) on a small planar arm, fast.

The arm is three links in the XY plane on a root that moves in X, Y and (never) Z, plus a custom
property that moves no joint. Its joint positions are posed here by hand, and a reduction's keys
are played as Blender plays them (core/fcurves.py), so every error below is measured without the
reduction's own bookkeeping.
"""

import numpy as np
import pytest

from core import reduce as reduce_module
from core.bezier import fit_all
from core.errors import ParameterError
from core.fcurves import BEZIER, FCurveKeys, evaluate_fcurve
from core.reduce import RELATIVE_TOLERANCE, Reduction, channel_tolerances

LINKS = np.array([0.4, 0.3, 0.2])  # metres
T = 121
KEY_POSE = 48  # the elbow's sharp bend peaks here
N_JOINTS = 4  # the root and the end of each link
# channels: root x, y, z (m), the three link angles (rad), a custom property
REACH = np.array([LINKS.sum(), LINKS[1:].sum(), LINKS[2]])  # how far each angle can swing a joint
SENSITIVITY = np.concatenate([np.ones(3), REACH, [0.0]])
INFLUENCE = np.zeros((N_JOINTS, 7), dtype=bool)
INFLUENCE[:, :3] = True
for _k in range(3):
    INFLUENCE[_k + 1:, 3 + _k] = True  # angle k turns every joint past link k


def arm_values(n=T):
    t = np.arange(n) / (n - 1)
    return np.stack([
        0.3 * t + 0.05 * np.sin(2 * np.pi * t),
        0.02 * np.sin(3 * np.pi * t),
        np.full(n, 0.1),  # the root never moves up or down
        0.8 * np.sin(2 * np.pi * t),
        0.9 * np.exp(-(((t - KEY_POSE / (n - 1)) / 0.06) ** 2)),
        0.5 * np.cos(5 * t),
        np.linspace(0.0, 3.0, n) ** 2,  # a custom property
    ], axis=1)


def pose(values, rows=None):
    """(N, 4, 3) joint positions: the root, then each link's end."""
    values = np.asarray(values, dtype=np.float64)
    heading = np.cumsum(values[:, 3:6], axis=1)
    steps = LINKS[:, None] * np.stack([np.cos(heading), np.sin(heading), np.zeros_like(heading)], axis=2)
    root = values[:, None, :3]
    return np.concatenate([root, root + np.cumsum(steps, axis=1)], axis=1)


VALUES = arm_values()
ORIGINAL = pose(VALUES)


def arm(frames=(KEY_POSE,), values=VALUES, positions=pose, **kwargs):
    return Reduction(values, positions, frames, SENSITIVITY, INFLUENCE, **kwargs)


def error_cm(curves, original=ORIGINAL):
    return np.linalg.norm(pose(curves) - original, axis=2) * 100.0


def played(reduction):
    """(T, C) the reduction's keys as Blender plays them."""
    n = len(reduction.values)
    curves = []
    for c in range(reduction.values.shape[1]):
        frames, values, left, right = reduction.channel_keys(c)
        keys = FCurveKeys(np.stack([frames, values], axis=1), "CONSTANT", left, right,
                          np.full(len(frames), BEZIER))
        curves.append(evaluate_fcurve(keys, np.arange(n)))
    return np.stack(curves, axis=1)


def keyed_everywhere_error(frames):
    """Max error (cm) of every channel keyed on `frames`, fitted as the reduction fits."""
    return error_cm(fit_all(VALUES, np.array(sorted(frames)))).max()


def check_consistent(reduction):
    """Keys on kept frames only, with both ends; the reported errors are the played ones."""
    kept = set(reduction.frames)
    assert {0, T - 1} <= kept and reduction.frames == sorted(kept)
    for keys in reduction.keys:
        assert keys[0] == 0 and keys[-1] == T - 1 and set(keys) <= kept
    errors = error_cm(played(reduction))
    np.testing.assert_allclose(reduction.errors_cm, errors, atol=1e-5)
    assert reduction.max_cm == pytest.approx(errors.max(), abs=1e-5)
    assert reduction.mean_cm == pytest.approx(errors.mean(), abs=1e-5)
    return errors


@pytest.mark.parametrize("bound", [0.4, 2.0])
def test_refined_and_thinned_keys_play_within_the_bound(bound):
    reduction = arm()
    assert reduction.refine(bound) is True
    assert check_consistent(reduction).max() <= bound
    frames, keys = reduction.frames, reduction.n_keys
    assert KEY_POSE in frames
    assert reduction.thin(0.75 * bound, bound) is True
    assert reduction.frames == frames and reduction.n_keys < keys
    assert check_consistent(reduction).max() <= bound
    assert len(reduction.keys[2]) == 2  # the still channel: the ends only


def test_a_looser_bound_keeps_fewer_frames_and_keys():
    counts = []
    for bound in (0.1, 1.0, 4.0):
        reduction = arm()
        reduction.refine(bound)
        frames = len(reduction.frames)
        reduction.thin(0.75 * bound, bound)
        counts.append((frames, reduction.n_keys))
    assert counts[0][0] > counts[1][0] > counts[2][0] >= 3
    assert counts[0][1] > counts[1][1] > counts[2][1]


def test_every_frame_refinement_adds_is_needed():
    bound = 0.5
    reduction = arm()
    reduction.refine(bound)
    frames = reduction.frames
    assert keyed_everywhere_error(frames) <= bound
    added = set(frames) - {0, KEY_POSE, T - 1}
    assert len(added) >= 3
    for f in added:
        assert keyed_everywhere_error(set(frames) - {f}) > bound, f


def test_a_zero_bound_keeps_every_frame_that_errs():
    reduction = arm(frames=())
    assert reduction.refine(0.0)
    assert reduction.max_cm == 0.0
    assert check_consistent(reduction).max() < 1e-5


def test_sliding_moves_frames_only_where_the_error_drops():
    """Greedy frames (largest error first) slid between their neighbours: the frames stay as
    many, the key pose and ends stay, and the worst error never grows past the bound."""
    reduction = arm()
    reduction.grow_to(6)
    before = reduction.frames
    worst = reduction.max_cm
    reduction.slide(np.inf)
    assert len(reduction.frames) == 6 and {0, KEY_POSE, T - 1} <= set(reduction.frames)
    assert reduction.frames != before  # the greedy frames are not the best places
    assert reduction.max_cm <= worst
    check_consistent(reduction)
    measured = np.zeros((T, N_JOINTS))
    measured[1, 3] = 1.0
    assert reduction.fix(measured, 0.5) is True  # what was measured after sliding is answered
    tight = arm()
    tight.grow_to(6)
    tight.slide(0.0)  # no move can keep every error within 0: nothing moves
    assert tight.frames == before


def estimate_cm(frames):
    """(T, J) the first-order error (no rig model) of every channel keyed on `frames`."""
    curves = fit_all(VALUES, np.array(sorted(frames)))
    return np.abs(curves - VALUES) * SENSITIVITY @ INFLUENCE.T * 100.0


@pytest.mark.parametrize("spacing, added", [(3, 1), (6, 1), (6, 5)])
def test_sliding_puts_frames_where_their_stretches_err_least(spacing, added):
    """Between key poses `spacing` frames apart, each frame added (one a stretch) moves to the
    place (any between its neighbours) of least worst error over its two stretches, if that is
    lower than where it is."""
    protected = list(range(0, T, spacing))
    reduction = Reduction(VALUES, None, protected, SENSITIVITY, INFLUENCE)
    reduction.grow_to(len(protected) + added)
    greedy = sorted(set(reduction.frames) - set(protected))
    expected = set()
    for f in greedy:
        a = f - f % spacing

        def worst(g, a=a):
            return estimate_cm(set(protected) | {g})[a:a + spacing + 1].max()

        best = min(range(a + 1, a + spacing), key=worst)
        expected.add(best if worst(best) < worst(f) else f)
    assert len(expected - set(greedy)) >= min(added, 3)  # the greedy places are not the best
    reduction.slide(np.inf)
    assert set(reduction.frames) - set(protected) == expected
    np.testing.assert_allclose(reduction.errors_cm, estimate_cm(reduction.frames), atol=1e-9)


def test_pruning_drops_what_the_bound_does_not_need():
    reduction = arm()
    reduction.grow_to(12)
    loose = keyed_everywhere_error([0, KEY_POSE, T - 1]) + 1.0  # the key pose and ends meet it
    reduction.prune(loose)
    assert reduction.frames == [0, KEY_POSE, T - 1]
    check_consistent(reduction)
    assert reduction.refine(0.0) and reduction.max_cm == 0.0  # pruned frames can be kept again
    kept = arm()
    kept.grow_to(12)
    frames = kept.frames
    kept.prune(0.0)  # every added frame is needed for no error at all
    assert kept.frames == frames


def test_grow_to_keeps_the_frames_of_largest_error():
    """Each round keeps, in every stretch between kept frames, its frame of largest error, the
    worst stretches first while frames are wanted."""
    ends = [0, T - 1]
    first = int(error_cm(fit_all(VALUES, np.array(ends))).max(axis=1).argmax())
    reduction = arm(frames=())
    reduction.grow_to(3)
    assert reduction.frames == sorted([0, first, T - 1])
    errors = error_cm(fit_all(VALUES, np.array(reduction.frames))).max(axis=1)
    left, right = errors[:first].argmax(), first + errors[first:].argmax()
    worse = left if errors[left] > errors[right] else right
    reduction.grow_to(4)
    assert reduction.frames == sorted([0, first, int(worse), T - 1])
    check_consistent(reduction)


def test_grow_to_gives_the_number_asked_with_less_error():
    means = []
    for n in (5, 9, 17):
        reduction = arm()
        reduction.grow_to(n)
        assert len(reduction.frames) == n and KEY_POSE in reduction.frames
        means.append(reduction.mean_cm)
    assert means[0] > means[1] > means[2]
    every = arm()
    every.grow_to(10 * T)  # more than there are: every frame that errs
    assert every.max_cm == 0.0 and len(every.frames) <= T


def test_thinning_a_loose_tolerance_keys_back_within_the_bound():
    """A channel tolerance far above the bound leaves kept frames (and the frames between them)
    above it: keys come back on the kept frames, no frame is added."""
    reduction = arm()
    reduction.refine(0.3)
    frames = reduction.frames
    assert reduction.thin(5.0, 0.3) is True
    assert reduction.frames == frames
    assert check_consistent(reduction).max() <= 0.3
    unbounded = arm()
    unbounded.refine(0.3)
    unbounded.thin(5.0)
    assert unbounded.n_keys < reduction.n_keys  # the bound cost keys


def test_thinning_without_a_bound_stays_within_the_tolerance_of_the_error_before():
    reduction = arm()
    reduction.grow_to(15)
    before = error_cm(played(reduction))
    keys = reduction.n_keys
    assert reduction.thin(0.5) is True
    assert reduction.n_keys < keys
    assert (check_consistent(reduction) <= before + 0.5 + 1e-9).all()
    also = arm()
    also.grow_to(15)
    assert also.thin(0.5, np.inf) is True  # an infinite bound is no bound
    assert also.keys == reduction.keys


def test_a_bound_per_frame_and_joint():
    """Where the bound is inf nothing is asked; where it is finite it holds."""
    bound = np.full((T, N_JOINTS), np.inf)
    bound[30:70, 3] = 0.2  # the hand, around the key pose
    reduction = arm()
    assert reduction.refine(bound)
    assert reduction.thin(0.15, bound)
    errors = check_consistent(reduction)
    assert (errors[30:70, 3] <= 0.2).all()
    assert errors.max() > 1.0  # elsewhere it is not held
    assert not [f for f in reduction.frames if 70 < f < T - 1]  # none needed past the window
    uniform = arm()
    uniform.refine(0.2)
    assert len(reduction.frames) < len(uniform.frames)


def test_a_bound_that_cannot_be_met_is_reported():
    """Against an original the rig cannot pose (1 cm off on one frame), no key meets 0.5 cm."""
    original = ORIGINAL.copy()
    original[70, 3, 2] += 0.01
    reduction = arm(original=original)
    assert reduction.refine(0.5) is False
    np.testing.assert_allclose(reduction.errors_cm, error_cm(played(reduction), original), atol=1e-9)


def test_the_original_given_is_what_is_measured_against():
    given, posed = arm(original=ORIGINAL), arm()
    for reduction in (given, posed):
        reduction.refine(0.5)
        reduction.thin(0.4, 0.5)
    assert given.keys == posed.keys
    np.testing.assert_allclose(given.errors_cm, posed.errors_cm, atol=1e-12)


def test_a_rig_posed_per_frame_is_posed_on_the_frames_measured():
    """Something unkeyed that moves the rig with time (a parent's drift) cancels out of the error
    only if every pose is taken on its own frame."""
    def drifting(values, rows):
        assert len(rows) == len(values)  # one frame per row of channel values
        return pose(values) + np.asarray(rows)[:, None, None] * np.array([0.002, -0.001, 0.0])

    still, drifted = arm(), arm(positions=drifting)
    for reduction in (still, drifted):
        assert reduction.refine(0.5)
    assert drifted.frames == still.frames
    np.testing.assert_allclose(drifted.errors_cm, still.errors_cm, atol=1e-9)


def test_without_a_rig_model_the_first_order_estimate_bounds_the_error():
    """With no poser the error is Σ |deviation| · sensitivity over the channels moving a joint;
    for rotations and translations that is at least the distance it moves."""
    reduction = arm(positions=None)
    assert reduction.refine(0.5) and reduction.thin(0.4, 0.5)
    curves = played(reduction)
    estimate = np.abs(curves - VALUES) * SENSITIVITY @ INFLUENCE.T * 100.0
    np.testing.assert_allclose(reduction.errors_cm, estimate, atol=1e-9)
    assert estimate.max() <= 0.5
    assert (error_cm(curves) <= estimate + 1e-9).all()


def test_pins_key_every_channel_of_the_joint():
    reduction = arm(pins=[(90, 2)])
    assert 90 in reduction.frames
    reduction.thin(5.0)
    for c in np.flatnonzero(INFLUENCE[2]):
        assert 90 in reduction.keys[c]
    assert check_consistent(reduction)[90, 2] < 1e-9
    assert 90 not in reduction.keys[5]  # the last angle does not move joint 2
    reduction.refine(0.5)
    assert 90 in reduction.frames  # pinned frames are never pruned


def test_measured_errors_are_keyed_on_the_nearest_kept_frame():
    """`fix`: every channel that moves the worst joint and deviates there gets a key on the kept
    frame nearest the error inside its segment; no frame is added."""
    frames = [0, 30, 60, 90, T - 1]
    for t, nearest in ((35, 30), (58, 60)):
        reduction = arm(frames=frames)
        reduction.thin(1000.0)  # every channel keyed on the ends only
        assert all(keys == [0, T - 1] for keys in reduction.keys)
        deviating = [c for c in np.flatnonzero(INFLUENCE[3]) if reduction.fitted[t, c] != VALUES[t, c]]
        assert len(deviating) >= 4
        measured = np.zeros((T, N_JOINTS))
        measured[t] = [0.5, 0.8, 1.0, 2.0]  # the hand is the worst
        assert reduction.fix(measured, 0.6) is True
        assert reduction.frames == frames
        assert [c for c, keys in enumerate(reduction.keys) if keys != [0, T - 1]] == deviating
        assert all(reduction.keys[c] == [0, nearest, T - 1] for c in deviating)
        check_consistent(reduction)


def test_forcing_keys_back_the_fewest_channels_that_err_most():
    """One joint moved by three channels of one shape and different sizes, its error the sum of
    each deviation times the channel's sensitivity: where the bound is exceeded, the channels
    are keyed largest first until what the rest add is within half the bound."""
    n = 41
    t = np.arange(n) / (n - 1)
    shape = np.sin(np.pi * t) ** 4
    sensitivity = np.array([1.0, 3.0, 0.2])
    weights = np.array([5.0, 1.0, 0.5])  # cm per unit of `shape`'s deviation
    values = shape[:, None] * weights / sensitivity / 100.0
    deviation = np.abs(fit_all(shape[:, None], np.array([0, n - 1]))[:, 0] - shape)
    worst = int(np.argmax(np.where(np.arange(n) == 20, 0.0, deviation)))  # not a kept frame
    rest = (weights[1] + weights[2]) * deviation[worst]  # once the largest is keyed
    bound = 2.0 * rest * 1.005
    assert weights.sum() * deviation[worst] > bound
    reduction = Reduction(values, None, [20], sensitivity, np.ones((1, 3), dtype=bool))
    assert reduction.thin(1000.0, bound)
    assert reduction.keys == [[0, 20, n - 1], [0, n - 1], [0, n - 1]]


def test_a_bound_unmet_on_one_frame_is_met_on_every_other():
    """The original 1 cm off what the rig can pose on one frame: refinement and thinning say
    the bound is not met, and meet it everywhere else without keeping frames to no avail."""
    original = ORIGINAL.copy()
    original[70, 3, 2] += 0.01
    reduction = arm(original=original)
    assert reduction.refine(0.5) is False
    frames = reduction.frames
    assert reduction.thin(0.3, 0.5) is False
    assert reduction.frames == frames
    errors = error_cm(played(reduction), original)
    np.testing.assert_allclose(reduction.errors_cm, errors, atol=1e-5)
    assert np.unique(np.argwhere(errors > 0.5)[:, 0]).tolist() == [70]


def test_thinning_with_no_tolerance_keeps_the_error():
    reduction = arm()
    reduction.refine(0.5)
    before = reduction.errors_cm.copy()
    assert reduction.thin(0.0) is True
    np.testing.assert_allclose(reduction.errors_cm, before, atol=1e-9)


def test_the_first_frame_may_be_a_key_pose_and_the_root_pinned():
    assert arm(frames=[0, 5, T - 1]).frames == [0, 5, T - 1]
    pinned = arm(frames=(), pins=[(0, 1), (7, 0)])
    assert pinned.frames == [0, 7, T - 1]
    assert all(7 in pinned.keys[c] for c in range(3))  # the root's channels


def test_two_frames_are_enough():
    reduction = arm(values=VALUES[:2], frames=(), original=ORIGINAL[:2])
    assert reduction.frames == [0, 1] and reduction.max_cm == 0.0
    assert reduction.refine(0.1) and reduction.thin(0.1, 0.1)


def test_refining_then_fixing_what_was_measured():
    reduction = arm()
    reduction.refine(1.0)
    measured = reduction.errors_cm * 10.0  # as if it were played worse than the model says
    assert (measured > 1.0).any()
    assert reduction.fix(measured, 1.0) is True


def test_grow_to_after_thinning_adds_frames_not_keys_on_the_kept_ones():
    reduction = arm()
    reduction.refine(1.0)
    reduction.thin(5.0)
    kept = set(reduction.frames)
    before = [set(keys) for keys in reduction.keys]
    reduction.grow_to(len(kept) + 3)
    assert len(reduction.frames) == len(kept) + 3
    assert [set(keys) & kept for keys in reduction.keys] == before


def test_measured_errors_on_a_kept_frame_key_it():
    frames = [0, 30, 60, 90, T - 1]
    reduction = arm(frames=frames)
    reduction.thin(1000.0)  # every channel keyed on the ends only
    deviating = [c for c in np.flatnonzero(INFLUENCE[2]) if reduction.fitted[60, c] != VALUES[60, c]]
    assert len(deviating) >= 3
    measured = np.zeros((T, N_JOINTS))
    measured[[0, 60, T - 1], 2] = 2.0  # the ends are keyed on every channel already
    assert reduction.fix(measured, 1.0) is True
    assert reduction.frames == frames
    assert [c for c, keys in enumerate(reduction.keys) if keys != [0, T - 1]] == deviating
    assert all(reduction.keys[c] == [0, 60, T - 1] for c in deviating)


def test_refining_after_thinning_meets_a_tighter_bound():
    reduction = arm()
    reduction.refine(1.0)
    reduction.thin(5.0)
    assert reduction.max_cm > 1.0
    assert reduction.refine(0.5) is True
    assert check_consistent(reduction).max() <= 0.5


def test_a_still_pose_needs_no_frame():
    still = np.zeros((T, 7))
    reduction = arm(values=still, frames=())
    reduction.grow_to(10)  # no frame errs: none is kept
    assert reduction.frames == [0, T - 1] and reduction.max_cm == 0.0
    assert reduction.refine(0.0) and reduction.frames == [0, T - 1]


def test_measured_errors_where_no_channel_can_take_a_key_keep_the_frame():
    reduction = arm(frames=())
    measured = np.zeros((T, N_JOINTS))
    measured[40, 1] = 2.0
    assert reduction.fix(measured, 1.0) is True  # no kept frame inside the ends' segment
    assert reduction.frames == [0, 40, T - 1]
    check_consistent(reduction)


def test_measured_errors_no_channel_explains_keep_the_frame():
    """Where the host plays an error that no channel deviates for, no key can help: the frame
    is kept."""
    frames = [0, 30, 60, 90, T - 1]
    reduction = arm(values=np.zeros((T, 7)), frames=frames)
    reduction.thin(1000.0)
    measured = np.zeros((T, N_JOINTS))
    measured[35, 3] = 1.0
    assert reduction.fix(measured, 0.5) is True
    assert reduction.frames == sorted(frames + [35])


def test_thinning_keeps_no_frame_where_no_key_can_help():
    """An error no channel explains (the original 1 cm off a still pose between kept frames):
    thinning says the bound is not met and keeps no frame for it; `fix` would."""
    frames = [0, 30, 60, 90, T - 1]
    original = pose(np.zeros((T, 7)))
    original[35, 3, 2] += 0.01
    reduction = arm(values=np.zeros((T, 7)), frames=frames, original=original)
    assert reduction.thin(1000.0, 0.5) is False
    assert reduction.frames == frames


def test_measured_errors_on_fully_keyed_frames_cannot_be_fixed():
    reduction = arm()
    keys = [list(k) for k in reduction.keys]
    for t in (0, KEY_POSE, T - 1):
        measured = np.zeros((T, N_JOINTS))
        measured[t, 3] = 2.0
        assert reduction.fix(measured, 1.0) is False
    assert reduction.keys == keys
    assert reduction.fix(np.zeros((T, N_JOINTS)), 1.0) is False  # nothing above the bound


def test_channel_tolerances_follow_the_sensitivity():
    values = np.array([[0.0, 1.0, 5.0], [2.0, 3.0, 1.0], [1.0, 2.0, 9.0]])
    got = channel_tolerances(values, np.array([0.5, 2.0, 0.0]), 1.0)
    np.testing.assert_allclose(got, [0.01 / 0.5, 0.01 / 2.0, RELATIVE_TOLERANCE * 8.0])


def test_float32_channels_stay_float32():
    for dtype, expected in ((np.float32, np.float32), (np.float64, np.float64), (np.int64, np.float64)):
        reduction = arm(values=VALUES.astype(dtype), frames=(), original=ORIGINAL)
        assert reduction.errors_cm.dtype == expected and reduction.fitted.dtype == expected
        assert reduction.original.dtype == expected  # the poses too: half the memory in float32


def test_errors_are_posed_in_batches_as_in_one(monkeypatch):
    whole = arm()
    whole.refine(0.5)
    monkeypatch.setattr(reduce_module, "ROWS_PER_BATCH", 7)
    batched = arm()
    batched.refine(0.5)
    assert batched.frames == whole.frames
    np.testing.assert_allclose(batched.errors_cm, whole.errors_cm, atol=1e-12)


@pytest.mark.parametrize("call, message", [
    (lambda: arm(frames=[T]), "frame 121 is outside the range 0..120"),
    (lambda: arm(frames=[-1]), "frame -1 is outside"),
    (lambda: arm(values=VALUES[:1]), r"frames >= 2.*\(1, 7\)"),
    (lambda: arm(values=VALUES[:, 0]), "shape"),
    (lambda: Reduction(VALUES, pose, (), np.ones(6), INFLUENCE), r"sensitivity must be \(7,\)"),
    (lambda: Reduction(VALUES, pose, (), SENSITIVITY, INFLUENCE[:3]), r"influence \(4, 7\)"),
    (lambda: Reduction(VALUES, None, (), SENSITIVITY),
     "^a reduction without a rig model needs the channels' influence$"),
    (lambda: arm(pins=[(10, N_JOINTS)]), "one of the 4 joints"),
    (lambda: arm(pins=[(10, -1)]), "one of the 4 joints"),
    (lambda: arm(pins=[(T, 1)]), "outside the range"),
    (lambda: arm().refine(-0.1), ">= 0 cm"),
    (lambda: arm().refine(np.nan), ">= 0 cm"),
    (lambda: arm().prune(-1.0), ">= 0 cm"),
    (lambda: arm().thin(-0.1), "tolerance must be a length >= 0 cm"),
    (lambda: arm().thin(np.inf), "tolerance"),
    (lambda: arm().thin(np.nan), "tolerance"),
    (lambda: arm().thin(0.5, -1.0), ">= 0 cm"),
])
def test_bad_input_is_a_parameter_error(call, message):
    with pytest.raises(ParameterError, match=message):
        call()


def test_defaults_without_sensitivity_or_influence():
    """No sensitivity: a unit of every channel moves a joint a metre; no influence: every
    channel moves every joint."""
    reduction = Reduction(VALUES, pose)
    assert reduction.frames == [0, T - 1]
    assert reduction.sensitivity.tolist() == [1.0] * 7 and reduction.influence.all()
    assert reduction.influence.shape == (N_JOINTS, 7)
    assert reduction.refine(1.0)
    check_consistent(reduction)
