"""Body points found from a skeleton's shape: its hierarchy and where its joints are.

Names cannot cover every studio's rig, so the skeleton is the first witness. A humanoid is a
pelvis from which two legs leave downwards and a trunk rises to a chest, from which two arms
leave and a neck and head continue upwards. `find_body` tries every joint as the pelvis and
every branching joint of its trunk as the chest, scores the legs' and arms' symmetry, and keeps
the best. Inside a limb, the joints are told apart by proportions (upper arm about 1.3 forearms,
thigh about one shin, collar, hand and foot short) and, where several frames are given, by
where the chain bends: twist bones never bend, knees and elbows do. Everything is a ratio of
lengths or an angle, so the unit, the up axis and the rest pose (T, A, relaxed) do not matter.
Which side is the left, and what the names add, is `structure_names`' business.
"""

import math
import re

import numpy as np

from .errors import MappingError

COINCIDENT = 1e-3  # of the body size: joints this close are one joint (zero-length bones)
STRAIGHT_DEG = 1.0  # a joint that never bends more than this is inside a bone (a twist bone)
# upper / lower segment ratio, then in upper+lower: most collar or hip offset, most hand or
# foot, least width between the two shoulder or hip joints
ARM = (1.27, 0.65, 0.55, 0.35)
LEG = (1.0, 0.35, 0.45, 0.1)
CANDIDATES = 8  # joint choices per limb tried in pairs
LIMB_TOLERANCE = 0.1  # |log| of the length ratio of a pair of limbs that costs nothing
MIN_BRANCH = 0.05  # of the body size: shorter branches are fingers, toes, face or helper bones
MAX_BRANCHES = 6  # longest branches of a fork tried as limbs (legs and trunk, arms and head)
MAX_ASYMMETRY = 0.25  # |log| of the length ratio of the two arms or the two legs
HELPER = re.compile(r"(^|[^a-z])(org|mch|ik|fk|ctrl|pole|helper|twist|roll|target|prop|tgt)"
                    r"($|[^a-z])", re.I)


class Skeleton:
    """Hierarchy, sampled positions (F, J, 3) and derived lengths of a rig."""

    def __init__(self, names, parents, positions):
        self.names = list(names)
        self.parents = list(parents)
        pos = np.asarray(positions, dtype=np.float64)
        self.pos = pos[None] if pos.ndim == 2 else pos
        self.ref = self.pos[0]
        self.points = self.ref.tolist()
        n = len(self.parents)
        self.children = [[] for _ in range(n)]
        for j, p in enumerate(self.parents):
            if p >= 0:
                self.children[p].append(j)
        up = np.array([max(p, 0) for p in self.parents], dtype=np.int64)
        bone = np.median(np.linalg.norm(self.pos - self.pos[:, up], axis=2), axis=0)
        self.bone = bone = np.where(np.asarray(self.parents) >= 0, bone, 0.0)
        length, reach, main = bone.tolist(), [0.0] * n, [-1] * n  # longest path down, its first child
        for j in range(n - 1, -1, -1):
            for c in self.children[j]:
                if length[c] + reach[c] > reach[j] or main[j] < 0:
                    reach[j], main[j] = max(reach[j], length[c] + reach[c]), c
        self.reach, self.main = np.array(reach), main
        self.size = max(reach, default=0.0)
        self.helper = [bool(HELPER.search(name)) for name in self.names]
        self._branches, self._bends = {}, {}
        self.total = [a + b for a, b in zip(length, reach)]

    def dist(self, a, b):
        """Distance between joints `a` and `b` in the reference pose."""
        return math.dist(self.points[a], self.points[b])

    def branch(self, c):
        """Length of the longest chain through joint `c`'s bone and below it."""
        return self.total[c]

    def path(self, start):
        """The joints from `start` down the longest chain to a leaf."""
        out = [start]
        while self.main[out[-1]] >= 0:
            out.append(self.main[out[-1]])
        return out

    def branches(self, j):
        """The longest child branches of `j` (a limb, not a finger or face bone), looking
        through a child that sits on `j` and forks again."""
        if j not in self._branches:
            self._branches[j] = self._find_branches(j)
        return self._branches[j]

    def _find_branches(self, j):
        out = []
        total = self.total
        for c in self.children[j]:
            forks = sum(1 for g in self.children[c] if total[g] > 0.3 * total[c])
            if forks >= 2 and self.bone[c] <= 0.05 * total[c]:
                out.extend(self.branches(c))
            elif self.branch(c) > MIN_BRANCH * self.size:
                out.append(c)
        return sorted(out, key=self.branch, reverse=True)[:MAX_BRANCHES]

    def bend(self, a, b, c):
        """Largest angle (degrees) over the frames between the bones a→b and b→c."""
        if (a, b, c) not in self._bends:
            self._bends[a, b, c] = self._bend(a, b, c)
        return self._bends[a, b, c][0]

    def bend_range(self, a, b, c):
        """How much (degrees) the angle between the bones a→b and b→c changes over the frames."""
        self.bend(a, b, c)
        return self._bends[a, b, c][1]

    def _bend(self, a, b, c):
        u, v = self.pos[:, b] - self.pos[:, a], self.pos[:, c] - self.pos[:, b]
        cos = np.einsum("fi,fi->f", u, v) / np.maximum(
            np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-12)
        angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        return float(angle.max()), float(angle.max() - angle.min())


def limb_joints(sk, base, start, shape):
    """Candidates (score, root, middle, end, next, length) for a limb leaving joint `base`
    through child `start`, best first.

    The chain is the longest path; joints on top of their parent and, with several frames,
    joints that never bend (twist bones) are skipped. Of the remaining joints, the three whose
    two segments have the limb's proportions, with little before and after them, score best;
    a hand or foot that ends the chain or forks (fingers) scores better.
    """
    ratio, most_before, most_after = shape[:3]
    path = sk.path(start)
    kept, last = [], base
    for j in path:
        if sk.dist(j, last) > COINCIDENT * sk.size:
            kept.append(j)
            last = j
    if _moves(sk, kept):  # a fork, or the joint before a last bone, is a joint even held still
        inner = [j for a, j, c in zip(kept, kept[1:], kept[2:]) if len(sk.children[j]) > 1
                 or not sk.children[sk.main[j]] or sk.bend(a, j, c) > STRAIGHT_DEG]
        kept = [kept[0], *inner, kept[-1]]
    along = np.cumsum([sk.dist(kept[0], base)] + [sk.dist(a, b) for a, b in zip(kept, kept[1:])]) if kept else []
    found = []
    for i in range(min(3, len(kept) - 2)):
        for k in range(i + 1, len(kept) - 1):
            for m in range(k + 1, len(kept)):
                # both > 0: kept joints lie apart, and a joint dropped between two was straight
                upper, lower = along[k] - along[i], along[m] - along[k]
                length = upper + lower
                score = abs(np.log(upper / lower / ratio))
                score += 2 * max(0.0, along[i] / length - most_before)
                score += 2 * max(0.0, (along[-1] - along[m]) / length - most_after)
                if len(sk.pos) > 1:
                    score -= 0.002 * min(sk.bend(kept[i], kept[k], kept[m]), 60.0)
                if len(sk.children[kept[m]]) != 1:
                    score -= 0.1  # a hand ends where fingers fork, or the chain stops
                nxt = kept[m + 1] if m + 1 < len(kept) else None
                found.append((score, kept[i], kept[k], kept[m], nxt, length))
    return sorted(found)[:CANDIDATES]


def _moves(sk, chain):
    """Whether the frames bend the chain at all: a still motion (or one pose) says nothing of
    twist bones."""
    return any(sk.bend_range(a, b, c) > STRAIGHT_DEG for a, b, c in zip(chain, chain[1:], chain[2:]))


def limb_pair(sk, a, b, shape):
    """The best (left-or-right, other) candidates of two limbs: as long as each other, and as far
    apart at their roots as a body is wide (a collar or hip bone starts near the middle, the
    shoulder or hip joint does not)."""
    best = None
    roots = sorted({c[1] for c in a}), sorted({c[1] for c in b})
    gaps = np.linalg.norm(sk.pos[:, roots[0]][:, :, None] - sk.pos[:, roots[1]][:, None], axis=3).mean(axis=0)
    for ca in a:
        for cb in b:
            width = gaps[roots[0].index(ca[1]), roots[1].index(cb[1])]
            narrow = max(0.0, 1 - width / ((ca[5] + cb[5]) / 2) / shape[3])
            score = ca[0] + cb[0] + 2 * narrow + max(0.0, _symmetry(ca[5], cb[5]) - LIMB_TOLERANCE)
            if best is None or score < best[0]:
                best = (score, ca[1:5], cb[1:5])
    return best[1], best[2]


def unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _tip(sk, start):
    return sk.path(start)[-1]


def _first_step(sk, fork, start):
    """Where a branch first leaves its fork: a neck rises, whatever hair hangs from the head."""
    for j in sk.path(start):
        if sk.dist(j, fork) > 0.02 * sk.size:
            return sk.ref[j] - sk.ref[fork]
    return sk.ref[_tip(sk, start)] - sk.ref[fork]


def _chest_candidates(sk, torso):
    """Joints along the trunk's longest chain with three or more branches (arms and neck)."""
    return [j for j in sk.path(torso) if len(sk.branches(j)) >= 3]


def _pairs(items):
    return [(a, b) for i, a in enumerate(items) for b in items[i + 1:]]


def _symmetry(a, b):
    return abs(np.log(max(a, 1e-12) / max(b, 1e-12)))


def _humanoid_at(sk, p):
    """The best humanoid with pelvis `p`, as (score, parts), or None."""
    best = None
    roots = sk.branches(p)
    for torso in roots:
        for chest in _chest_candidates(sk, torso):
            up = unit(sk.ref[chest] - sk.ref[p])
            if not np.any(up):
                continue
            legs = []
            for c in roots:
                if c == torso:
                    continue
                tip = sk.ref[_tip(sk, c)] - sk.ref[p]
                if np.dot(unit(tip), up) < -0.5:
                    legs.append(c)
            tops = sk.branches(chest)
            heads = [c for c in tops if np.dot(unit(_first_step(sk, chest, c)), up) > 0.3]
            longest_leg = max((sk.branch(c) for c in legs), default=0.0)
            longest_arm = max((sk.branch(c) for c in tops), default=0.0)
            for la, lb in _pairs(legs):
                leg_score = _symmetry(sk.branch(la), sk.branch(lb))
                for aa, ab in _pairs(tops):
                    arm_score = _symmetry(sk.branch(aa), sk.branch(ab))
                    if max(leg_score, arm_score) > MAX_ASYMMETRY:
                        continue
                    head = max((h for h in heads if h not in (aa, ab)), key=sk.branch, default=None)
                    if head is not None:
                        leg = (sk.branch(la) + sk.branch(lb)) / 2
                        arm = (sk.branch(aa) + sk.branch(ab)) / 2
                        if not 0.4 < leg / arm < 3.0:
                            continue
                        # the legs and arms are the longest pairs: a skirt or cape is shorter
                        score = leg_score + arm_score + 2 - leg / longest_leg - arm / longest_arm
                        score += 0.01 * sum(sk.helper[j] for j in (p, la, lb, aa, ab, head, chest))
                        if best is None or score < best[0]:
                            best = (score, dict(pelvis=p, chest=chest, head=head,
                                                legs=(la, lb), arms=(aa, ab), up=up))
    return best


def _describe(sk):
    """What a rig that is no humanoid has: its long chains, and which way they leave."""
    root = int(np.argmax(sk.reach - 1e-9 * np.arange(len(sk.reach))))
    chains = [c for c in sk.branches(root) if sk.branch(c) > 0.2 * sk.size]
    down = sum(1 for c in chains if sk.ref[_tip(sk, c)][2] < sk.ref[root][2])
    return (f"{len(chains)} limb chains leave its biggest fork {sk.names[root]!r}, "
            f"{down} below it and {len(chains) - down} above")


def find_body(names, parents, positions):
    """{body point: joint index} of a humanoid from its shape, or MappingError saying what it is.

    `positions` is (J, 3) for a rest pose or (F, J, 3) for sampled frames (the first is the
    reference pose). Sides are "a" and "b"; `structure_names.combine` tells which is the left.
    """
    sk = Skeleton(names, parents, positions)
    if len(sk.names) < 5 or sk.size <= 0:
        raise MappingError(("pelvis",), f"not a humanoid: {len(sk.names)} bones, no body to map")
    best = None
    for p in range(len(sk.names)):
        if len(sk.branches(p)) >= 3:
            found = _humanoid_at(sk, p)
            if found and (best is None or found[0] < best[0]):
                best = found
    if best is None:
        raise MappingError(("pelvis",), f"not a humanoid: {_describe(sk)}; a humanoid has two legs "
                           "below a pelvis and two arms and a head above it")
    parts = best[1]
    body = {"pelvis": parts["pelvis"], "chest": parts["chest"]}
    trunk = between(sk, parts["pelvis"], parts["chest"])
    moved = [j for j in trunk if sk.dist(j, parts["pelvis"]) > COINCIDENT * sk.size]
    body["spine"] = moved[0] if moved else parts["chest"]
    above = [j for j in sk.path(parts["head"])
             if sk.dist(j, parts["chest"]) > COINCIDENT * sk.size]
    forks = [j for j in above[1:] if len(sk.children[j]) >= 2]
    if len(above) >= 2:
        body["neck"] = above[0]
        body["head"] = forks[0] if forks else above[-1]
    elif above:
        body["head"] = above[0]
    sides = {}
    for tag, (a, b) in (("arm", parts["arms"]), ("leg", parts["legs"])):
        base = parts["chest"] if tag == "arm" else parts["pelvis"]
        shape = ARM if tag == "arm" else LEG
        limbs = [limb_joints(sk, base, start, shape) for start in (a, b)]
        for start, limb in zip((a, b), limbs):
            if not limb:
                raise MappingError(("pelvis",), f"not a humanoid: the {tag} from {sk.names[start]!r} "
                                   "has fewer than three joints")
        sides[tag, "a"], sides[tag, "b"] = limb_pair(sk, *limbs, shape)
    across = [np.mean(sk.pos[:, sides[tag, "a"][0]] - sk.pos[:, sides[tag, "b"][0]], axis=0) for tag in ("arm", "leg")]
    if np.dot(*across) < 0:  # side a is one side of the body, arm and leg
        sides["arm", "a"], sides["arm", "b"] = sides["arm", "b"], sides["arm", "a"]
    for side in "ab":
        shoulder, elbow, hand, _ = sides["arm", side]
        hip, knee, foot, toe = sides["leg", side]
        body.update({f"shoulder_{side}": shoulder, f"elbow_{side}": elbow, f"hand_{side}": hand,
                     f"hip_{side}": hip, f"knee_{side}": knee, f"foot_{side}": foot})
        if toe is not None:
            body[f"toe_{side}"] = toe
    return body, sk, parts["up"]


def between(sk, top, joint):
    """Joints strictly between `top` and its descendant `joint`, top down."""
    out = []
    j = sk.parents[joint]
    while j >= 0 and j != top:
        out.append(j)
        j = sk.parents[j]
    return out[::-1]
