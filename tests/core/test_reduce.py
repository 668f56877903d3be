"""Compression to keyframes (core/reduce.py) on the synthetic performer of core/synth.py.

The performer's channels are its root position and an XYZ Euler triple per joint; posing them
is `core.motion.forward_kinematics`. Curves written by a reduction are evaluated as Blender
does (core/fcurves.py), independently of the reduction's own bookkeeping.
"""

import itertools

import numpy as np
import pytest

from bench.optimal_reference import OptimalReference
from core.bezier import auto_clamped_handles, bezier_handles, fit_all, fit_segment, long_segment_fit
from core.contacts import contact_bound, contact_pins, find_contacts
from core.errors import MappingError, ParameterError
from core.fcurves import BEZIER, FCurveKeys, evaluate_fcurve
from core.metrics import joint_errors_cm
from core.motion import Motion, forward_kinematics
from core.reduce import Reduction
from core.rotations import euler_matrix
from core.synth import keypose_rig


def euler_xyz(m):
    """Angles (a, b, c) with m = Rx(a) @ Ry(b) @ Rz(c) (|b| < 90°), as euler_matrix(·, 'ZYX')."""
    b = np.arcsin(np.clip(m[..., 0, 2], -1, 1))
    return np.stack([np.arctan2(-m[..., 1, 2], m[..., 2, 2]), b, np.arctan2(-m[..., 0, 1], m[..., 0, 0])], -1)


class Performer:
    """The synthetic rig as channels: values (T, C), the poser, sensitivity and influence."""

    def __init__(self, stride=1, **kwargs):
        rig, truth = keypose_rig(**kwargs)
        self.rig, self.truth = rig, truth // stride
        self.n_joints = len(rig.names)
        angles = euler_xyz(rig.local_rotations[::stride])
        self.values = np.concatenate([rig.root_positions[::stride], angles.reshape(len(angles), -1)], axis=1)
        below = np.zeros((self.n_joints, self.n_joints), dtype=bool)  # below[k, a]: a is an ancestor of k
        for k, p in enumerate(rig.parents):
            if p >= 0:
                below[k] = below[p]
                below[k, p] = True
        heads = rig.rest_heads
        reach = np.linalg.norm(rig.rest_tails - heads, axis=1)
        for a in range(self.n_joints):
            reach[a] = np.linalg.norm(heads[below[:, a]] - heads[a], axis=1).max(initial=reach[a])
        self.sensitivity = np.concatenate([np.ones(3), np.repeat(reach, 3)])
        root = np.ones((self.n_joints, 3), dtype=bool)
        self.influence = np.concatenate([root, np.repeat(below, 3, axis=1)], axis=1)

    def positions(self, values, rows=None):
        angles = values[:, 3:].reshape(len(values), self.n_joints, 3)
        return forward_kinematics(self.rig.parents, self.rig.rest_heads, values[:, :3],
                                  euler_matrix(angles, "ZYX"))

    def reduction(self, frames=None, **kwargs):
        frames = self.truth if frames is None else frames
        return Reduction(self.values, self.positions, frames, self.sensitivity, self.influence, **kwargs)


@pytest.fixture(scope="module")
def performer():
    return Performer(n_keyposes=4, seed=2)


def played(frames, values, left, right, n_frames):
    """Bézier keys evaluated on frames 0..n_frames-1 as Blender evaluates an F-curve."""
    co = np.stack([frames, values], axis=1)
    keys = FCurveKeys(co, "CONSTANT", left, right, np.full(len(frames), BEZIER))
    return evaluate_fcurve(keys, np.arange(n_frames))


def written_curves(reduction):
    """(T, C) the reduction's keys as Blender plays them."""
    n_frames, n_channels = reduction.values.shape
    return np.stack([played(*reduction.channel_keys(c), n_frames) for c in range(n_channels)], axis=1)


def written_errors(performer, reduction):
    original = performer.positions(performer.values)
    return joint_errors_cm(original, performer.positions(written_curves(reduction)))


def test_a_segment_reproduces_any_cubic():
    t = np.linspace(0.0, 1.0, 31)
    cubic = np.stack([2 - 3 * t + 5 * t ** 2 - 4 * t ** 3, np.cos(0.3) * t ** 3], axis=1)
    curve, controls = fit_segment(cubic)
    assert np.abs(curve - cubic).max() < 1e-9
    assert controls.shape == (4, 2) and np.allclose(controls[[0, 3]], cubic[[0, -1]])


def test_long_segments_are_fitted_as_short_ones(monkeypatch):
    """Past CACHED_SEGMENT the fit solves the normal equations in one pass, not with an
    operator: the same least squares, to rounding."""
    samples = np.cumsum(np.random.default_rng(3).normal(size=(301, 4)), axis=0)
    with_operator = fit_segment(samples)
    monkeypatch.setattr("core.bezier.CACHED_SEGMENT", 100)
    for mine, theirs in zip(fit_segment(samples), with_operator, strict=True):
        assert np.abs(mine - theirs).max() < 1e-9 * np.abs(samples).max()


@pytest.mark.parametrize("block", [4, 7, 64])
def test_long_segments_are_tested_from_power_sums_as_from_their_frames(monkeypatch, block):
    """A long segment's normal equations come from power sums over whole blocks of frames and
    the frames at either end: the same sums as over its frames, to rounding."""
    monkeypatch.setattr("core.channelcurves.POWER_BLOCK", block)
    values = np.cumsum(np.random.default_rng(5).normal(size=(400, 6)), axis=0)
    reduction = Reduction(values, None, influence=np.ones((1, 6), dtype=bool))
    channels = np.array([0, 2, 5])
    for a, b in [(0, 399), (3, 397), (block, 3 * block), (block - 1, 3 * block + 1), (10, 10 + block), (5, 8)]:
        direct = long_segment_fit(b - a)[0] @ values[a + 1:b][:, channels]
        assert np.abs(reduction._moments(channels, a, b) - direct).max() < 1e-9 * np.abs(direct).max()


def test_channel_major_values_reduce_as_frame_major_ones(performer):
    """Blender's channels come channel-major (a transposed array): the reduction's results do not
    depend on the layout."""
    reductions = [Reduction(values, performer.positions, performer.truth, performer.sensitivity, performer.influence)
                  for values in (np.ascontiguousarray(performer.values), np.asfortranarray(performer.values))]
    for reduction in reductions:
        reduction.refine(1.0)
        reduction.thin(0.75, 1.0)
    assert reductions[0].keys == reductions[1].keys
    assert np.array_equal(reductions[0].errors_cm, reductions[1].errors_cm)


def test_fitted_curves_are_what_blender_plays(performer):
    frames = np.array([0, 7, 8, 10, 60, 200, len(performer.values) - 1])  # gaps of 1, 2 and long ones
    fitted = fit_all(performer.values, frames)
    for c in range(0, performer.values.shape[1], 5):
        inner = np.array([fit_segment(performer.values[a:b + 1, c])[1][1:3]
                          for a, b in zip(frames, frames[1:], strict=False)])
        left, right = bezier_handles(frames, performer.values[frames, c], inner)
        curve = played(frames, performer.values[frames, c], left, right, len(performer.values))
        assert np.abs(curve - fitted[:, c]).max() < 1e-9


def test_fitted_handles_beat_automatic_ones(performer):
    frames = np.unique(np.concatenate([[0, len(performer.values) - 1], performer.truth,
                                       np.arange(0, len(performer.values), 40)]))
    fitted = fit_all(performer.values, frames)
    automatic = np.empty_like(fitted)
    for c in range(performer.values.shape[1]):
        y = performer.values[frames, c]
        automatic[:, c] = played(frames, y, *auto_clamped_handles(frames, y), len(performer.values))
    moving = np.ptp(performer.values, axis=0) > 1e-6
    rms = lambda curves: np.sqrt(((curves - performer.values) ** 2).mean(axis=0))  # noqa: E731
    assert (rms(fitted)[moving] <= rms(automatic)[moving] + 1e-12).all()
    original = performer.positions(performer.values)
    fitted_cm = joint_errors_cm(original, performer.positions(fitted))
    automatic_cm = joint_errors_cm(original, performer.positions(automatic))
    assert fitted_cm.mean() < 0.5 * automatic_cm.mean() and fitted_cm.max() < automatic_cm.max()


def test_automatic_handles_are_flat_at_extremes_and_ends():
    frames = np.array([0, 10, 14, 30, 31, 50])
    values = np.array([0.0, 2.0, 1.0, 3.0, 5.0, 4.0])
    left, right = auto_clamped_handles(frames, values)
    for i in (0, 1, 2, 4, 5):  # ends, maxima and minimum
        assert left[i, 1] == right[i, 1] == values[i]
    assert left[3, 1] < values[3] < right[3, 1] <= values[4]  # rising: clamped to the next key
    assert (left[:, 0] < frames).all() and (right[:, 0] > frames).all()


@pytest.mark.parametrize("bound", [2.0, 1.0, 0.3])
def test_refinement_holds_the_bound_as_played(performer, bound):
    reduction = performer.reduction()
    assert reduction.refine(bound)
    all_keys = reduction.n_keys
    assert reduction.thin(0.75 * bound, bound)
    errors = written_errors(performer, reduction)
    assert errors.max() <= bound + 1e-9
    assert np.allclose(errors, reduction.errors_cm, atol=1e-9)
    kept = set(reduction.frames)
    assert set(performer.truth) <= kept and {0, len(performer.values) - 1} <= kept
    assert all(set(keys) <= kept for keys in reduction.keys)
    assert reduction.n_keys < 0.75 * all_keys  # channels skip the kept frames they do not need
    static = np.flatnonzero(np.ptp(performer.values, axis=0) == 0)  # the root never moves up or down
    assert len(static) and all(len(reduction.keys[c]) == 2 for c in static)


def test_a_tighter_bound_keeps_more_frames(performer):
    counts = []
    for bound in (4.0, 1.0, 0.25):
        reduction = performer.reduction()
        reduction.refine(bound)
        counts.append(len(reduction.frames))
    assert counts[0] <= counts[1] < counts[2] < len(performer.values) / 10


def test_no_frame_refinement_kept_can_go(performer):
    bound = 1.0
    reduction = performer.reduction()
    reduction.refine(bound)
    reference = OptimalReference(performer.values, performer.positions, max_gap=1)
    frames = reduction.frames
    assert reference.error_cm(frames)[1] <= bound
    for f in set(frames) - set(performer.truth) - {0, len(performer.values) - 1}:
        assert reference.error_cm([g for g in frames if g != f])[1] > bound


def test_grow_to_a_number_of_frames(performer):
    errors = []
    for n in (10, 20, 40):
        reduction = performer.reduction()
        reduction.grow_to(n)
        assert len(reduction.frames) == n
        errors.append(reduction.mean_cm)
    assert errors[0] > errors[1] > errors[2]


def test_thinning_without_a_bound_stays_near_the_full_error(performer):
    reduction = performer.reduction()
    before = reduction.errors_cm.copy()
    keys = reduction.n_keys
    assert reduction.thin(0.25)
    assert reduction.n_keys < keys
    assert (written_errors(performer, reduction) <= before + 0.25 + 1e-9).all()


def test_without_a_rig_model_the_estimate_bounds_the_error(performer):
    reduction = Reduction(performer.values, None, performer.truth, performer.sensitivity, performer.influence)
    assert reduction.refine(1.0) and reduction.thin(0.75, 1.0)
    assert written_errors(performer, reduction).max() <= 1.0


def test_measured_errors_are_fixed_on_the_kept_frames(performer):
    reduction = performer.reduction()
    reduction.refine(2.0)
    reduction.thin(1.5, 2.0)
    frames, keys = reduction.frames, reduction.n_keys
    measured = reduction.errors_cm * 2.0  # as if Blender played it worse than the model says
    while (measured > 2.0).any():
        assert reduction.fix(measured, 2.0)
        measured = reduction.errors_cm * 2.0
    assert reduction.n_keys > keys and set(frames) <= set(reduction.frames)


def test_pins_key_the_pinned_joint_everywhere(performer):
    foot = performer.rig.names.index("LeftAnkle")
    reduction = performer.reduction(pins=[(100, foot)])
    reduction.thin(5.0)
    pinned = np.flatnonzero(performer.influence[foot])
    assert all(100 in reduction.keys[c] for c in pinned)
    assert reduction.errors_cm[100, foot] < 1e-9


def test_dynamic_programming_is_optimal(performer):
    small = Performer(stride=24, n_keyposes=2, seed=5)  # 15 frames of big swings
    reference = OptimalReference(small.values, small.positions)
    last = len(small.values) - 1
    for k in (3, 4, 5):
        every = [(0, *inner, last) for inner in itertools.combinations(range(1, last), k - 2)]
        errors = np.array([reference.error_cm(frames) for frames in every])
        best_max, best_mean = reference.frames(k, "max"), reference.frames(k, "mean")
        assert len(best_max) == len(best_mean) == k
        assert reference.error_cm(best_max)[1] == pytest.approx(errors[:, 1].min(), rel=1e-9)
        assert reference.error_cm(best_mean)[0] == pytest.approx(errors[:, 0].min(), rel=1e-9)
    with_frame_7 = [i for i, frames in enumerate(every) if 7 in frames]
    constrained = reference.frames(5, "max", required=[7])
    assert 7 in constrained
    assert reference.error_cm(constrained)[1] == pytest.approx(errors[with_frame_7, 1].min())
    bound = np.sort(errors[:, 1])[len(errors) // 2]  # one that 5 frames can meet, though not all of them
    fewest = reference.fewest(bound)
    assert reference.error_cm(fewest)[1] <= bound
    for n in range(len(fewest) - 2):  # fewer frames cannot meet it
        assert min(reference.error_cm((0, *inner, last))[1]
                   for inner in itertools.combinations(range(1, last), n)) > bound


def test_the_optimal_reference_beats_greedy_refinement():
    short = Performer(stride=4, n_keyposes=2, seed=3)
    reduction = short.reduction()
    reduction.refine(1.0)
    reference = OptimalReference(short.values, short.positions, max_gap=40)
    frames = reference.frames(len(reduction.frames), "max")
    assert reference.error_cm(frames)[1] <= reference.error_cm(reduction.frames)[1]
    assert len(reference.fewest(1.0)) <= len(reduction.frames)


def walk(fps=120.0, steps=6, cycle_s=1.0, stance=0.6, stride=1.4, lift=0.12):
    """A performer walking along -Y: each foot planted (still, on the ground) for `stance` of a
    gait cycle, then swung forward `stride` metres along an arc. Returns the Motion and each
    ankle's true contacts (start, end) in frames."""
    rig, _ = keypose_rig(n_keyposes=1)
    rest = rig.rest_heads
    n = int(round(steps * cycle_s * fps))
    t = np.arange(n) / fps
    speed = stride / cycle_s
    positions = np.repeat(rest[None], n, axis=0)
    positions[:, :, 1] -= speed * t[:, None]  # the body moves forward
    truth = {}
    for side, offset in (("Left", 0.0), ("Right", 0.5)):
        phase = (t / cycle_s + offset) % 1.0
        cycle = np.floor(t / cycle_s + offset)
        swing = np.clip((phase - stance) / (1 - stance), 0, 1)
        ease = 0.5 - 0.5 * np.cos(np.pi * swing)
        planted_y = -stride * (cycle + ease) + stride * offset
        ankle, toe, knee, hip = (rig.names.index(side + part) for part in ("Ankle", "Toe", "Knee", "Hip"))
        foot = np.stack([np.full(n, rest[ankle, 0]), rest[ankle, 1] + planted_y - stride * (stance - 0.5),
                         rest[ankle, 2] + lift * np.sin(np.pi * swing)], axis=1)
        positions[:, ankle] = foot
        positions[:, toe] = foot + (rest[toe] - rest[ankle])
        positions[:, knee] = 0.5 * (positions[:, hip] + foot) + np.array([0.0, -0.05, 0.0])
        on = phase < stance
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        truth[side] = [(s, e - 1) for s, e in zip(edges[::2], edges[1::2])]
    return Motion(positions, rig.names, rig.parents, fps, "walk"), truth


def test_contacts_of_a_walk():
    motion, truth = walk()
    contacts = find_contacts(motion)
    for side, point in (("Left", "foot_l"), ("Right", "foot_r")):
        found = [(c.start, c.end) for c in contacts if c.point == point]
        assert len(found) == len(truth[side])
        for (start, end), (true_start, true_end) in zip(found, truth[side], strict=True):
            assert abs(start - true_start) <= 3 and abs(end - true_end) <= 3
    assert {c.point for c in contacts} == {"foot_l", "toe_l", "foot_r", "toe_r"}
    pins = contact_pins(contacts)
    assert len(pins) == 2 * len(contacts) and all(motion.names[j].endswith(("Ankle", "Toe")) for _, j in pins)
    bound = contact_bound(contacts, motion.n_frames, motion.n_joints, 1.0)
    assert np.isfinite(bound).sum() == sum(c.end - c.start + 1 for c in contacts)


def test_contacts_need_feet():
    motion, _ = walk(steps=1)
    # feet whose names say nothing are found by the skeleton's shape
    names = [n.replace("Ankle", "Blob").replace("Toe", "Blub") for n in motion.names]
    assert {c.point for c in find_contacts(Motion(motion.positions, names, motion.parents, motion.fps))} >= {
        "foot_l", "foot_r"}
    # legs that end at the knees have none
    keep = [j for j, n in enumerate(motion.names) if not n.endswith(("Ankle", "Toe"))]
    parents = [keep.index(motion.parents[j]) if motion.parents[j] >= 0 else -1 for j in keep]
    with pytest.raises(MappingError, match="foot"):
        find_contacts(Motion(motion.positions[:, keep], [motion.names[j] for j in keep], parents, motion.fps))


def test_bad_input_is_a_parameter_error(performer):
    with pytest.raises(ParameterError, match="outside the range"):
        performer.reduction(frames=[len(performer.values)])
    with pytest.raises(ParameterError, match="shape"):
        Reduction(performer.values[:1], performer.positions)
    with pytest.raises(ParameterError, match=">= 0 cm"):
        performer.reduction().refine(-1.0)
    with pytest.raises(ParameterError, match="sensitivity"):
        Reduction(performer.values, performer.positions, sensitivity=np.ones(2))
    with pytest.raises(ParameterError, match="influence"):
        Reduction(performer.values, None)
    with pytest.raises(ParameterError, match="at least the 2"):
        OptimalReference(performer.values[:20], performer.positions).frames(1)
