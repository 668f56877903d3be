"""Blender's pose solver in numpy: pose bones' channels to armature-space bone matrices.

BKE_armature_mat_bone_to_pose and BKE_bone_parent_transform_calc_from_matrices, vectorised
over frames, with every inherit option; the usual bones (inheriting rotation and full scale,
local location) of a level of the hierarchy are solved together in one product. Arrays are
float32, as Blender poses. `posefk.ArmatureModel` is the interface; this module is its engine.
"""

import numpy as np

from .rotations import rotation_matrix, rotation_prop

FLT_EPSILON = float(np.finfo(np.float32).eps)
BONE_PROPS = ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale")
PROP_SIZES = {"location": 3, "rotation_quaternion": 4, "rotation_euler": 3, "rotation_axis_angle": 4,
              "scale": 3, "delta_location": 3, "delta_rotation_quaternion": 4, "delta_rotation_euler": 3,
              "delta_scale": 3}
DEFAULTS = {"location": (0, 0, 0), "rotation_quaternion": (1, 0, 0, 0), "rotation_euler": (0, 0, 0),
            "rotation_axis_angle": (0, 0, 1, 0), "scale": (1, 1, 1), "delta_location": (0, 0, 0),
            "delta_rotation_quaternion": (1, 0, 0, 0), "delta_rotation_euler": (0, 0, 0),
            "delta_scale": (1, 1, 1)}


def _transform(matrices, vectors):
    """matrices (..., 3, 3) @ vectors (..., 3), broadcast, as sums of columns (numpy's matmul
    takes an unblocked path for stacks of matrix-vector products)."""
    return (matrices[..., 0] * vectors[..., None, 0] + matrices[..., 1] * vectors[..., None, 1]
            + matrices[..., 2] * vectors[..., None, 2])


def affine(rot, loc):
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3], out[..., :3, 3], out[..., 3, 3] = rot, loc, 1.0
    return out


class Solver:
    """Blender's pose solver for an ArmatureModel, with what does not change between calls
    precomputed: offset matrices, static values, and the bones in levels of the hierarchy, where
    the usual bones (inheriting rotation and full scale, local location) are solved together.
    Arrays are bone-major, (J, n, ...), in an order of its own (`order`: the model's bone at each
    place): by depth, and in a level the usual bones with children, the usual leaves, the others,
    so that a level's usual bones are one contiguous block."""

    def __init__(self, model):
        given = np.array(model.parents, dtype=np.int64)
        depth = np.zeros(len(given), dtype=np.int64)
        for j, p in enumerate(given):
            depth[j] = depth[p] + 1 if p >= 0 else 0
        usual = ((given >= 0) & np.array(model.inherit_rotation, dtype=bool)
                 & (np.array(model.inherit_scale) == "FULL") & np.array(model.use_local_location, dtype=bool))
        has_children = np.zeros(len(given), dtype=bool)
        has_children[given[given >= 0]] = True
        self.order = np.lexsort((~has_children, ~usual, depth))
        self.place = np.argsort(self.order)  # the model's bone -> its place here
        parents = np.where(given[self.order] >= 0, self.place[np.maximum(given[self.order], 0)], -1)
        self.parents, depth = parents, depth[self.order]
        self.usual, self.has_children = usual[self.order], has_children[self.order]
        names = [model.names[j] for j in self.order]
        for flag in ("rotation_modes", "use_connect", "inherit_rotation", "inherit_scale", "use_local_location"):
            setattr(self, flag, [getattr(model, flag)[j] for j in self.order])
        self.rest = rest = model.rest[self.order]
        child = np.flatnonzero(parents >= 0)
        offsets = rest.copy()  # rest matrices are rigid: the inverse is the transpose
        parent_rot = rest[parents[child], :3, :3].transpose(0, 2, 1)
        offsets[child, :3, :3] = parent_rot @ rest[child, :3, :3]
        offset = rest[child, :3, 3] - rest[parents[child], :3, 3]
        offsets[child, :3, 3] = _transform(parent_rot, offset)
        self.offsets, self.offsets32 = offsets, offsets.astype(np.float32)
        self.static = {prop: np.array([[model.static.get((name, prop, i), DEFAULTS[prop][i])
                                        for i in range(PROP_SIZES[prop])] for name in names],
                                      dtype=np.float64).reshape(-1, PROP_SIZES[prop])
                       for prop in BONE_PROPS}
        self.groups = {}  # rotation mode -> its bones
        for j, mode in enumerate(self.rotation_modes):
            self.groups.setdefault(mode, []).append(j)
        self.groups = {mode: np.array(bones) for mode, bones in self.groups.items()}
        self.slot = {}  # bone name -> (rotation mode, position in its group, bone index)
        for mode, bones in self.groups.items():
            for position, j in enumerate(bones):
                self.slot[names[j]] = (mode, position, int(j))
        self.connected = np.array(self.use_connect, dtype=bool)
        self.levels = []  # ((first usual bone, first usual leaf, end of the usual bones), other bones)
        for d in range(int(depth.max(initial=-1)) + 1):
            at = np.flatnonzero(depth == d)
            first = int(at[0])
            end = first + int(np.count_nonzero(self.usual[at]))
            leaves = first + int(np.count_nonzero(self.usual[at] & self.has_children[at]))
            self.levels.append(((first, leaves, end), at[~self.usual[at]]))

    def local(self, channels, n):
        """The pose bones' own matrices, bone-major: rotation @ scale (J, n, 3, 3), and
        (bones, their locations (len(bones), n, 3)) for the bones with a location (connected
        bones have none: Blender ignores it). float32, as Blender keeps them."""
        by_prop = {}  # prop -> [(bone index or group position, component, values)]
        for (bone, prop, i), values in channels.items():
            slot = self.slot.get(bone)
            if slot is not None and prop in BONE_PROPS:
                by_prop.setdefault(prop, []).append((slot, i, values))
        n_bones = len(self.parents)
        rot = np.empty((n_bones, n, 3, 3), np.float32)
        for mode, bones in self.groups.items():
            prop = rotation_prop(mode)
            values = self._filled(prop, bones, n, [(pos, i, v) for (m, pos, _), i, v in by_prop.get(prop, ())
                                                   if m == mode])
            rot[bones if len(bones) < n_bones else slice(None)] = rotation_matrix(mode, values, np.float32)
        everyone = np.arange(n_bones)
        if "scale" in by_prop or np.any(self.static["scale"] != 1.0):
            scale = self._filled("scale", everyone, n,
                                 [(j, i, v) for (_, _, j), i, v in by_prop.get("scale", ())])
            rot *= scale[:, :, None, :]
        moved = {j for (_, _, j), _, _ in by_prop.get("location", ())}
        moved |= set(np.flatnonzero(np.any(self.static["location"] != 0.0, axis=1)).tolist())
        loc_bones = np.array(sorted(j for j in moved if not self.connected[j]), dtype=np.int64)
        position = {j: k for k, j in enumerate(loc_bones)}
        loc = self._filled("location", loc_bones, n, [(position[j], i, v) for (_, _, j), i, v in
                                                      by_prop.get("location", ()) if j in position])
        return rot, (loc_bones, loc)

    def _filled(self, prop, bones, n, animated):
        """(len(bones), n, size) float32 of a property: the static values, then the animated
        channels. Laid out components first, so that each component is one contiguous row."""
        values = np.empty((PROP_SIZES[prop], len(bones), n), np.float32)
        values[:] = self.static[prop][bones].T[:, :, None]
        for position, i, curve in animated:
            values[i, position] = curve
        return np.moveaxis(values, 0, -1)

    def pose(self, channels, n, heads_only=False):
        """(pose rotation-scale (J, n, 3, 3), heads (J, n, 3)) in armature space, bone-major,
        float32 (as Blender poses). With `heads_only` the rotation of bones without children is
        left uncomputed.

        A usual bone's pose is its parent's pose @ offset @ its own matrix, solved one level of
        the hierarchy at a time, the level's usual bones in one product."""
        chan_rot, (loc_bones, chan_loc) = self.local(channels, n)
        offsets, parents = self.offsets32, self.parents
        own_loc = dict(zip(loc_bones.tolist(), range(len(loc_bones)), strict=True))
        rot, loc = np.empty(chan_rot.shape, np.float32), np.empty((len(parents), n, 3), np.float32)
        for (first, leaves, end), other in self.levels:
            if end > first:
                # parent rotation @ a constant vector: broadcast products; @ a constant matrix: a
                # BLAS product; then @ the bones' own matrices, the level's bones in one product
                parent = parents[first:end]
                loc[first:end] = _transform(rot[parent], offsets[first:end, None, :3, 3]) + loc[parent]
                turned = leaves if heads_only else end  # the bones whose rotation is needed
                moved = [j for j in own_loc if first <= j < end]  # and those with a location of their own
                last = max([turned] + [j + 1 for j in moved])
                if last > first:
                    flat = rot[parent[:last - first]].reshape(last - first, 3 * n, 3)
                    rotscale = (flat @ offsets[first:last, :3, :3]).reshape(-1, n, 3, 3)
                    np.matmul(rotscale[:turned - first], chan_rot[first:turned], out=rot[first:turned])
                    for j in moved:
                        loc[j] += _transform(rotscale[j - first], chan_loc[own_loc[j]])
            for j in other:
                own = chan_loc[own_loc[j]] if j in own_loc else np.zeros((n, 3))
                parent = None if parents[j] < 0 else affine(rot[parents[j]], loc[parents[j]])
                out = self.bone_to_pose(j, affine(chan_rot[j], own), parent)
                rot[j], loc[j] = out[:, :3, :3], out[:, :3, 3]
        return rot, loc

    def bone_to_pose(self, j, chan, parent_pose):
        """BKE_armature_mat_bone_to_pose of one bone (n, 4, 4), with every inherit option."""
        rotscale, loc_mat, post_scale = self.parent_transform(j, parent_pose)
        out = rotscale @ chan
        out[:, :3, 3] = _transform(loc_mat[..., :3, :3], chan[:, :3, 3]) + loc_mat[..., :3, 3]
        return out if post_scale is None else _rescale_axes(out, post_scale)

    def parent_transform(self, j, parent_pose):
        """BKE_bone_parent_transform_calc_from_matrices: (rotscale, loc_mat, post_scale or None)."""
        offs = self.offsets[j]
        local_location = self.use_local_location[j]
        if parent_pose is None:
            if local_location:
                return offs, offs, None
            loc_mat = np.eye(4)
            loc_mat[:3, 3] = offs[:3, 3]
            return offs, loc_mat, None
        mode, use_rotation = self.inherit_scale[j], self.inherit_rotation[j]
        full = use_rotation and mode == "FULL"
        post_scale = None
        if full:
            rotscale = parent_pose @ offs
        else:
            if use_rotation:
                tmat = parent_pose
                if mode in ("NONE", "AVERAGE"):
                    tmat = _orthogonalize_stable(tmat, True)
                elif mode == "ALIGNED":
                    tmat, post_scale = _normalize_axes(_orthogonalize_stable(tmat, False))
                elif mode == "NONE_LEGACY":
                    tmat, _ = _normalize_axes(tmat)
            else:
                tmat = np.broadcast_to(self.rest[self.parents[j]], parent_pose.shape)
                if mode == "FULL":
                    tmat = _rescale_axes(tmat, _axis_lengths(parent_pose))
                elif mode == "FIX_SHEAR":
                    tmat = _rescale_axes(tmat, _size_fix_shear(parent_pose))
                elif mode == "ALIGNED":
                    post_scale = _size_fix_shear(parent_pose)
            if mode == "AVERAGE":
                tmat = tmat.copy()
                tmat[..., :3, :3] *= np.cbrt(np.abs(_volume_scale(parent_pose)))[..., None, None]
            rotscale = tmat @ offs
            if mode == "FIX_SHEAR":
                rotscale = _orthogonalize_stable(rotscale, False)
        if not local_location:
            loc_mat = affine(parent_pose[..., :3, :3], (parent_pose @ offs[:, 3])[..., :3])
        elif not full:
            loc_mat = parent_pose @ offs
        else:
            loc_mat = rotscale
        return rotscale, loc_mat, post_scale


# Blender's matrix helpers (BLI_math_matrix), on the axis columns of (..., 4, 4) matrices


def _axis_lengths(m):
    return np.linalg.norm(m[..., :3, :3], axis=-2)


def _normalized(v):
    """Unit vectors (..., 3) and lengths; zero where shorter than Blender's 1e-35 squared."""
    length = np.linalg.norm(v, axis=-1)
    ok = length * length > 1e-35
    return np.where(ok[..., None], v / np.where(ok, length, 1.0)[..., None], 0.0), np.where(ok, length, 0.0)


def _rescale_axes(m, scale):
    out = m.copy()
    out[..., :3, :3] *= scale[..., None, :]
    return out


def _normalize_axes(m):
    """normalize_m4_ex: unit axis columns, and the lengths they had."""
    out, lengths = m.copy(), np.empty(m.shape[:-2] + (3,))
    for i in range(3):
        out[..., :3, i], lengths[..., i] = _normalized(m[..., :3, i])
    return out, lengths


def _volume_scale(m):
    return np.linalg.det(m[..., :3, :3])


def _size_fix_shear(m):
    """mat4_to_size_fix_shear: axis lengths scaled so their product is the volume scale."""
    size = _axis_lengths(m)
    volume = np.prod(size, axis=-1)
    safe = np.where(volume != 0, volume, 1.0)
    factor = np.where(volume != 0, np.cbrt(np.abs(_volume_scale(m) / safe)), 1.0)
    return size * factor[..., None]


def _orthogonalize_stable(m, normalize):
    """orthogonalize_m4_stable(m, 1, normalize): Y kept, X and Z made orthogonal to it by plane
    projection and to each other symmetrically; without `normalize` the volume is kept."""
    m = m.copy()
    v1, v2, v3 = m[..., :3, 1].copy(), m[..., :3, 0].copy(), m[..., :3, 2].copy()
    len_sq = np.sum(v1 * v1, axis=-1)
    ok = len_sq > 0
    safe = np.where(ok, len_sq, 1.0)[..., None]
    v2 = np.where(ok[..., None], v2 - v1 * (np.sum(v2 * v1, axis=-1)[..., None] / safe), v2)
    v3 = np.where(ok[..., None], v3 - v1 * (np.sum(v3 * v1, axis=-1)[..., None] / safe), v3)
    if normalize:
        v1 = np.where(ok[..., None], v1 / np.sqrt(safe), v1)
    n2, length2 = _normalized(v2)
    n3, length3 = _normalized(v3)
    cos_angle = np.sum(n2 * n3, axis=-1)
    sheared = (np.abs(cos_angle) > 1e-4) & (np.abs(cos_angle) < 1.0 - FLT_EPSILON)
    if np.any(sheared):
        angle = np.arccos(np.clip(cos_angle, -1, 1))
        target = angle + (np.pi / 2 - angle) / 2
        fixed2 = n2 - n3 * cos_angle[..., None]
        fixed2 = fixed2 * (np.sin(target) / np.maximum(np.linalg.norm(fixed2, axis=-1), 1e-300))[..., None]
        fixed2 = fixed2 + n3 * np.cos(target)[..., None]
        fixed3, _ = _normalized(np.cross(np.cross(fixed2, n3), fixed2))
        n2 = np.where(sheared[..., None], fixed2, n2)
        n3 = np.where(sheared[..., None], fixed3, n3)
        if not normalize:
            keep = np.sqrt(np.sin(angle))
            v2 = np.where(sheared[..., None], n2 * (length2 * keep)[..., None], v2)
            v3 = np.where(sheared[..., None], n3 * (length3 * keep)[..., None], v3)
    if normalize:
        v2, v3 = n2, n3
    m[..., :3, 1], m[..., :3, 0], m[..., :3, 2] = v1, v2, v3
    return m
