"""The animator's edits: the markers as they stand, and key poses added or deleted by hand.

Detection is a first draft; the user drags, deletes and adds Keypose's markers (those named
`KP …`, `writing.is_own_marker`), and `marker_frames` reads them back for the reduction. The
key-pose list edits the key poses `detect` stored on the armature, and keeps the markers of the
chosen target in step: one marker more or less, the others keep their frames (and are renumbered
by time where they still carry Keypose's own `KP <n>` name).
"""

import re

from ..core.errors import KeyposeError
from . import api, guards, writing

NUMBERED = re.compile(rf"{re.escape(writing.MARKER_PREFIX)}\d+$")


def marker_frames(obj, target):
    """The frames of Keypose's markers in `target` ('SCENE' or 'ACTION') now, sorted, each once."""
    return sorted({m.frame for markers in writing.marker_collections(obj, target) for m in markers
                   if writing.is_own_marker(m)})


def add_keypose(obj, frame, target):
    """A key pose (and its marker) at scene `frame`, inside the detected range; its list index."""
    found = _editable(obj, target)
    last = found.frame_start + found.n_frames - 1
    if not found.frame_start <= frame <= last:
        raise KeyposeError(f"frame {frame} is outside the range {found.frame_start}..{last} the key poses "
                           "were found in")
    if any(k.frame == frame for k in found.keyposes):
        raise KeyposeError(f"frame {frame} is a key pose already")
    item = found.keyposes.add()
    item.frame, item.score, item.by_user = frame, 0.0, True
    index = sum(k.frame < frame for k in found.keyposes)
    found.keyposes.move(len(found.keyposes) - 1, index)
    for markers in writing.marker_collections(obj, target):
        if not any(writing.is_own_marker(m) and m.frame == frame for m in markers):
            markers.new(writing.MARKER_PREFIX + "0").frame = frame
        renumber(markers)
    found.active_keypose = index
    return index


def remove_keypose(obj, index, target):
    """Delete the key pose at list `index` and Keypose's markers on its frame; its frame."""
    found = _editable(obj, target)
    if not 0 <= index < len(found.keyposes):
        raise KeyposeError(f"{obj.name} has no key pose number {index + 1} (it has {len(found.keyposes)})")
    frame = found.keyposes[index].frame
    found.keyposes.remove(index)
    for markers in writing.marker_collections(obj, target):
        for marker in [m for m in markers if writing.is_own_marker(m) and m.frame == frame]:
            markers.remove(marker)
        renumber(markers)
    found.active_keypose = min(index, len(found.keyposes) - 1)
    return frame


def renumber(markers):
    """Keypose's numbered markers (`KP <n>`) named by their rank in time among its markers."""
    own = sorted((m for m in markers if writing.is_own_marker(m)), key=lambda m: m.frame)
    for rank, marker in enumerate(own):
        if NUMBERED.match(marker.name):
            marker.name = f"{writing.MARKER_PREFIX}{rank + 1}"


def _editable(obj, target):
    """The key poses `detect` stored on `obj`, checked before anything changes: found in the action
    the armature plays, both local."""
    if target not in {"SCENE", "ACTION"}:
        raise KeyposeError(f"marker target must be SCENE or ACTION, not {target!r}")
    guards.require_local(obj)
    api.stored_keyposes(obj)  # found, and in the action it plays
    guards.require_markable(obj, target)
    return obj.keypose
