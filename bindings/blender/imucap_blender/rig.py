"""The armature and the frame conversion (docs/blender.md, "Frames").

imucap's world is ENU (x east, y north, z up, metres), right-handed and z up like Blender's: the armature object's
space is taken as imucap's world with no change of axes (Blender +X east, +Y north, +Z up). So a pose keeps its
heading: a performer facing north faces Blender +Y, and the armature object's own transform places the whole
capture in the scene.

Rest pose: the T-pose, built from the description's joint offsets (each joint from its parent's joint in the T-pose
body frame: x forward, y left, z up), facing Blender -Y (the way Blender's front view looks at a character): the body
frame is turned onto the armature's axes by A, a rotation of -90 deg about Z (forward -> -Y, left -> +X, up -> +Z).
Each bone runs from its joint along the description's `bone_m`; its roll puts the bone's Z axis along the body's
up (z) for bones that lie across it (arms, fingers, feet) and along the body's forward (x) for bones that run along
it (spine, neck, legs), so the bone axes are C_i in the body frame and B_i = A C_i in the armature (bone.matrix_local).

Pose: q_i = q_world_segment turns segment-frame vectors into the world, and the segment frame is the body frame in
the T-pose, so a bone's axes in the pose are q_i C_i. Blender composes a bone's pose as parent pose x rest offset x
the bone's own rotation (rotation_quaternion, in the bone's rest frame), which gives
    rotation_quaternion_i = c_i^-1 (q_parent^-1 q_i) c_i       with c_i = a^-1 b_i (the quaternion of C_i)
    rotation_quaternion_root = b_root^-1 q_root c_root
and the pelvis bone's location = B_root^T (root - rest head): its head lands on the snapshot's root. The other
heads follow from the rest offsets. The roll only enters through c_i: any roll (a bound armature's own) gives the
same world rotations.
"""

import math

import bpy
from mathutils import Matrix, Quaternion, Vector

# Body frame -> armature axes at rest: -90 deg about Z.
A = Quaternion((math.cos(-math.pi / 4), 0.0, 0.0, math.sin(-math.pi / 4)))
DEFAULT_NAME = "imucap"


def _bone_axes(bone_m):
    """C_i: the bone's axes (columns X, Y, Z) in the body frame; Y along bone_m."""
    y = Vector(bone_m)
    if y.length < 1e-6:
        y = Vector((0.0, 0.0, 1.0))
    y.normalize()
    ref = Vector((1.0, 0.0, 0.0)) if abs(y.z) > 0.7 else Vector((0.0, 0.0, 1.0))
    z = ref - y * ref.dot(y)
    z.normalize()
    x = y.cross(z)
    return Matrix((x, y, z)).transposed()


def rest_positions(skeleton):
    """Each joint's rest position in the body frame (the sums of the joint offsets)."""
    positions = []
    for name, parent, offset, bone_m in skeleton:
        base = Vector((0.0, 0.0, 0.0)) if parent < 0 else positions[parent]
        positions.append(base + Vector(offset))
    return positions


def build_armature(context, skeleton, name=DEFAULT_NAME):
    """A new armature object `name` with one bone per node, in the rest pose above; returns the object."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    context.scene.collection.objects.link(obj)
    view_layer = context.view_layer
    previous = view_layer.objects.active
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    rot_a = A.to_matrix()
    positions = rest_positions(skeleton)
    bones = []
    for i, (bone_name, parent, offset, bone_m) in enumerate(skeleton):
        bone = data.edit_bones.new(bone_name)
        length = max(Vector(bone_m).length, 0.01)
        matrix = (rot_a @ _bone_axes(bone_m)).to_4x4()
        matrix.translation = rot_a @ positions[i]
        bone.head = matrix.translation
        bone.tail = matrix.translation + matrix.col[1].to_3d() * length
        bone.matrix = matrix
        bone.length = length
        if parent >= 0:
            bone.parent = bones[parent]
            bone.use_connect = False
        bone.use_deform = True
        bones.append(bone)
    bpy.ops.object.mode_set(mode="OBJECT")
    view_layer.objects.active = previous if previous is not None else obj
    obj["imucap_skeleton"] = True
    return obj


def binds(obj, skeleton):
    """True when `obj` is an armature with a bone for every node (names as the description's)."""
    if obj is None or obj.type != "ARMATURE":
        return False
    names = obj.data.bones.keys()
    return all(name in names for name, _, _, _ in skeleton)


class Rig:
    """Applies snapshots to an armature's pose bones (the conversion above)."""

    def __init__(self, obj, skeleton):
        self.obj = obj
        self.names = [name for name, _, _, _ in skeleton]
        self.parents = [parent for _, parent, _, _ in skeleton]
        self.pose_bones = [obj.pose.bones[name] for name in self.names]
        self.b = []
        self.c = []
        self.rest_heads = []
        a_inv = A.inverted()
        for pb in self.pose_bones:
            local = pb.bone.matrix_local
            b = local.to_quaternion()
            self.b.append(b)
            self.c.append(a_inv @ b)
            self.rest_heads.append(local.translation.copy())
            pb.rotation_mode = "QUATERNION"
        self.root_basis = self.pose_bones[0].bone.matrix_local.to_3x3().transposed()
        self.last = [None] * len(self.names)  # the last rotation applied per bone (for sign continuity)

    def local_rotations(self, quats, root, last=None):
        """(per bone rotation_quaternion, root location) for one pose: quats are (w, x, y, z) q_world_segment in
        node order, root the pelvis joint (world ENU, m). Each rotation is kept on the side of `last` (the previous
        pose's, updated; default the live pose's) so that keys interpolate the short way."""
        last = self.last if last is None else last
        world = [Quaternion(q).normalized() for q in quats]
        out = []
        for i, q in enumerate(world):
            p = self.parents[i]
            if p < 0:
                local = self.b[i].inverted() @ q @ self.c[i]
            else:
                local = self.c[i].inverted() @ (world[p].inverted() @ q) @ self.c[i]
            prev = last[i]
            if prev is not None and prev.dot(local) < 0.0:
                local.negate()
            last[i] = local
            out.append(local)
        location = self.root_basis @ (Vector(root) - self.rest_heads[0])
        return out, location

    def apply(self, quats, root):
        rotations, location = self.local_rotations(quats, root)
        for pb, q in zip(self.pose_bones, rotations):
            pb.rotation_quaternion = q
        self.pose_bones[0].location = location
        return rotations, location


def slerp(a, b, t):
    """Quaternion slerp of (w, x, y, z) tuples, the shorter way."""
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if dot < 0.0:
        b = (-b[0], -b[1], -b[2], -b[3])
        dot = -dot
    if dot > 0.9995:
        out = [x + (y - x) * t for x, y in zip(a, b)]
    else:
        theta = math.acos(min(1.0, dot))
        s = math.sin(theta)
        wa, wb = math.sin((1.0 - t) * theta) / s, math.sin(t * theta) / s
        out = [wa * x + wb * y for x, y in zip(a, b)]
    n = math.sqrt(sum(x * x for x in out))
    return tuple(x / n for x in out)


class Resampler:
    """Poses at the scene's frame rate from solved frames (t, quats, root) fed in time order: key k shows the body
    at t_first + k / fps, each segment slerped and the root lerped between the two frames around that time (the
    BVH export's resampling, docs/recording.md)."""

    def __init__(self, fps):
        self.fps = fps
        self.t_first = None
        self.prev = None
        self.k = 0

    def feed(self, t, quats, root):
        """The keys that this frame completes: [(k, quats, root)]."""
        keys = []
        if self.t_first is None:
            self.t_first = t
        while True:
            t_k = self.t_first + self.k / self.fps
            if t_k > t + 1e-9:
                break
            if self.prev is None or t_k >= t - 1e-9 or t <= self.prev[0]:
                keys.append((self.k, quats, root))
            else:
                pt, pq, proot = self.prev
                u = (t_k - pt) / (t - pt)
                keys.append((self.k, [slerp(a, b, u) for a, b in zip(pq, quats)],
                             tuple(x + (y - x) * u for x, y in zip(proot, root))))
            self.k += 1
        self.prev = (t, quats, root)
        return keys


def keyframes(rig, keys, start):
    """[(scene frame, rotations, location)] for keys [(k, quats, root)], key k at scene frame start + k."""
    last = [None] * len(rig.names)
    out = []
    for k, quats, root in keys:
        rotations, location = rig.local_rotations(quats, root, last)
        out.append((start + k, rotations, location))
    return out


def write_action(obj, name, frames, rig):
    """Keyframes on `obj` from `frames`: [(scene frame, [rotation_quaternion per bone], root location)], as one new
    action (linear interpolation between the keys); returns the action."""
    action = bpy.data.actions.new(name)
    if obj.animation_data is None:
        obj.animation_data_create()
    obj.animation_data.action = action
    if not frames:
        return action
    count = len(frames)
    numbers = [float(f[0]) for f in frames]
    for i, bone_name in enumerate(rig.names):
        path = 'pose.bones["%s"].rotation_quaternion' % bone_name
        for k in range(4):
            _curve(action, path, k, bone_name, numbers, [f[1][i][k] for f in frames], count)
    root_path = 'pose.bones["%s"].location' % rig.names[0]
    for k in range(3):
        _curve(action, root_path, k, rig.names[0], numbers, [f[2][k] for f in frames], count)
    return action


def _curve(action, path, index, group, numbers, values, count):
    curve = action.fcurves.new(path, index=index, action_group=group)
    curve.keyframe_points.add(count)
    co = [0.0] * (2 * count)
    co[0::2] = numbers
    co[1::2] = values
    curve.keyframe_points.foreach_set("co", co)
    curve.keyframe_points.foreach_set("interpolation", [1] * count)  # LINEAR
    curve.update()
