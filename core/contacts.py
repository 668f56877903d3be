"""Foot contacts: where a foot rests on the ground, so that a reduction can pin the start and
end of each and the feet of a reduced walk do not slide."""

from dataclasses import dataclass

import numpy as np

from .errors import MappingError
from .motion import upright
from .skeleton import body_size, map_motion

CONTACT_POINTS = ("foot_l", "toe_l", "foot_r", "toe_r")
CONTACT_ERROR_CM = 1.0  # how far a planted foot may drift when only key poses are asked for


@dataclass(frozen=True)
class Contact:
    point: str  # the body point (foot_l, toe_r ...)
    joint: int  # its joint in the motion
    start: int  # first and last frame of the contact
    end: int


def find_contacts(motion, body_map=None, height=0.03, speed=0.15, min_duration_s=0.1, gap_s=0.05):
    """Where a foot (or toe) rests on the ground: it is low and slow.

    Low: within `height` body sizes of the lowest level the point reaches (its 2nd percentile
    height, so a stray frame does not set the floor; an ankle never goes as low as a toe).
    Slow: it moves less than `speed` body sizes per second (central differences over 1/60 s).
    Runs of contact frames closer than `gap_s` merge, and shorter than `min_duration_s` go.
    """
    mapping = map_motion(motion, body_map, required=()).points
    found = [p for p in CONTACT_POINTS if p in mapping]
    if not any(p.startswith("foot") for p in found):
        raise MappingError(["foot_l", "foot_r"], "contacts need the feet: cannot find foot_l or foot_r "
                           "(set them by hand, body-point override)")
    if "pelvis" in mapping and "head" in mapping:  # heights along the character's up (motion.upright)
        motion = upright(motion, mapping["pelvis"], mapping["head"])[0]
    size = body_size(motion, mapping)
    fps = motion.fps
    reach = max(1, int(round(fps / 120)))
    min_frames = max(1, int(round(min_duration_s * fps)))
    gap_frames = int(round(gap_s * fps))
    contacts = []
    for point in found:
        joint = motion.index(mapping[point])
        path = motion.positions[:, joint]
        low = path[:, 2] <= np.percentile(path[:, 2], 2) + height * size
        padded = np.concatenate([path[:1].repeat(reach, 0), path, path[-1:].repeat(reach, 0)])
        velocity = (padded[2 * reach:] - padded[:-2 * reach]) * fps / (2 * reach)
        slow = np.linalg.norm(velocity, axis=1) <= speed * size
        for start, end in _runs(low & slow, gap_frames, min_frames):
            contacts.append(Contact(point, joint, start, end))
    return sorted(contacts, key=lambda c: (c.start, c.point))


def _runs(mask, gap, min_length):
    """(start, end) of the runs of True, gaps of at most `gap` False frames closed first."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    runs = [[s, e - 1] for s, e in zip(edges[::2], edges[1::2], strict=True)]
    merged = []
    for run in runs:
        if merged and run[0] - merged[-1][1] - 1 <= gap:
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    return [(int(s), int(e)) for s, e in merged if e - s + 1 >= min_length]


def contact_pins(contacts):
    """(frame, joint) pins of the start and end of each contact, for `Reduction(pins=...)`."""
    return sorted({(f, c.joint) for c in contacts for f in (c.start, c.end)})


def contact_bound(contacts, n_frames, n_joints, max_error_cm):
    """(T, J) bound: `max_error_cm` on each contact's joint during the contact, inf elsewhere."""
    bound = np.full((n_frames, n_joints), np.inf)
    for c in contacts:
        bound[c.start:c.end + 1, c.joint] = max_error_cm
    return bound
