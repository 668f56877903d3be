"""Shape and names together: which side is the left, and whose joint each body point takes.

`structure.find_body` finds a humanoid's joints with its sides as 'a' and 'b'. Names say
which is the left where they can; else the way the toes, knees and face point does. Where a
name and the shape disagree on a limb, the shape wins (with a warning) unless the two are one
short bone apart (a wrist bone and a hand bone), which the shape cannot tell apart.
"""

import numpy as np

from .structure import COINCIDENT, between, find_body, unit


def facing_left(sk, body, up):
    """How sure (> 0) that side 'a' is the character's left, from what points forwards.

    With left = hip_a - hip_b, forward is left × up. Toes point forwards from the feet, knees
    bend forwards from the hip–foot line, and face bones (eyes, jaw) lie in front of the head.
    """
    left = unit(np.mean(sk.pos[:, body["hip_a"]] - sk.pos[:, body["hip_b"]], axis=0)
                 + np.mean(sk.pos[:, body["shoulder_a"]] - sk.pos[:, body["shoulder_b"]], axis=0))
    forward = np.array([left[1] * up[2] - left[2] * up[1], left[2] * up[0] - left[0] * up[2],
                        left[0] * up[1] - left[1] * up[0]])
    votes = 0.0
    for s in "ab":
        foot = sk.pos[:, body[f"foot_{s}"]]
        if f"toe_{s}" in body:
            votes += np.dot(unit(np.mean(sk.pos[:, body[f"toe_{s}"]] - foot, axis=0)), forward)
        mid = (sk.pos[:, body[f"hip_{s}"]] + foot) / 2
        bend = np.mean(sk.pos[:, body[f"knee_{s}"]] - mid, axis=0)
        votes += 0.5 * np.dot(bend, forward) / max(np.linalg.norm(bend), 1e-3 * sk.size)
    head = body.get("head")
    face = [c for c in sk.children[head] if sk.branch(c) < 0.1 * sk.size] if head is not None else []
    if face:
        steps = sk.ref[face] - sk.ref[head]
        steps /= np.maximum(np.linalg.norm(steps, axis=1, keepdims=True), 1e-12)
        votes += 0.2 * float(np.mean(steps @ forward))
    return float(votes)


LIMB_KINDS = ("shoulder", "elbow", "hand", "hip", "knee", "foot", "toe")


def combine(names, parents, positions, by_name, sides):
    """Shape and names together: ({point: joint}, {point: evidence}, warnings).

    `by_name` is the names' own mapping ({point: joint}), `sides` each joint's side as its
    name says ('l', 'r' or ''). Names decide which side is the left where they say it, else
    the facing direction does. A limb point where names
    and shape disagree takes the shape's joint, with a warning; a centre point takes the
    name's joint if it lies on the trunk (the names know a rig's own idea of spine and chest).
    """
    body, sk, up = find_body(names, parents, positions)
    warnings = []

    def same(i, j):
        return i == j or bool(np.all(np.linalg.norm(sk.pos[:, i] - sk.pos[:, j], axis=1)
                                     <= COINCIDENT * sk.size))

    votes = 0
    for kind in LIMB_KINDS:
        for side, sign in (("a", 1), ("b", -1)):
            j = body.get(f"{kind}_{side}")
            if j is None:
                continue
            votes += sign * ((sides[j] == "l") - (sides[j] == "r"))
    if votes:
        a_is_left = votes > 0
    else:
        facing = facing_left(sk, body, up)
        a_is_left = facing >= 0
        if abs(facing) < 0.2:
            warnings.append("left and right could not be told apart (no toes, knees or face point "
                            "forwards, no side in the names); check the sides or set them by hand")
    rename = {"a": "l", "b": "r"} if a_is_left else {"a": "r", "b": "l"}
    shaped = {}
    for point, j in body.items():
        kind, _, side = point.partition("_")
        shaped[f"{kind}_{rename[side]}" if side else point] = j
    top = body.get("head", body["chest"])
    trunk = {body["pelvis"], top} | set(between(sk, body["pelvis"], top)) | set(sk.path(top))
    chosen, evidence = {}, {}
    for point in set(shaped) | set(by_name):
        s, n = shaped.get(point), by_name.get(point)
        centre = "_" not in point
        if s is None:
            below = n is not None and (n in trunk if centre else _below(sk, n, shaped.get(
                f"foot_{point[-1]}" if point.startswith("toe") else point, -1)))
            if below:
                chosen[point], evidence[point] = n, "name"
            continue
        if n is None:
            chosen[point], evidence[point] = s, "structure"
        elif same(s, n) or not centre and _near(sk, shaped, point, s, n):
            chosen[point], evidence[point] = n, "both"
        elif centre and n in trunk:
            chosen[point], evidence[point] = n, "name"
        else:
            chosen[point], evidence[point] = s, "structure"
            if not (centre and _below(sk, s, n)):  # a root above the pelvis is no contradiction
                    warnings.append(f"{point}: the names say {names[n]!r}, the skeleton's shape says "
                                f"{names[s]!r}; the shape is used")
    return chosen, evidence, warnings


NEAR = 0.2  # of a limb's length: a named joint this close along the chain is the same point


def _near(sk, shaped, point, s, n):
    """Whether the name's joint `n` is one short bone from the shape's `s` on the same chain
    (a wrist bone and a hand bone): too close for the shape to tell, so the name decides."""
    if not (_below(sk, s, n) or _below(sk, n, s)):
        return False
    side = point[-1]
    ends = ("shoulder", "elbow", "hand") if point[:-2] in ("shoulder", "elbow", "hand") else ("hip", "knee", "foot")
    joints = [shaped.get(f"{e}_{side}") for e in ends]
    if None in joints:
        return False
    return sk.dist(s, n) <= NEAR * (sk.dist(joints[0], joints[1]) + sk.dist(joints[1], joints[2]))


def _below(sk, joint, ancestor):
    """Whether `joint` hangs (at any depth) from `ancestor`."""
    while joint >= 0:
        joint = sk.parents[joint]
        if joint == ancestor:
            return True
    return False
