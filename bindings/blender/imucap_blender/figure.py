"""A simple figure for an armature: one mesh, a tapered box along every bone, each box weighted wholly to its bone
and deformed by an Armature modifier, so that the captured motion renders."""

import bpy
from mathutils import Vector


def add_figure(context, armature, name=None):
    name = name or armature.name + "_figure"
    verts, faces, groups = [], [], []
    for bone in armature.data.bones:
        length = bone.length
        width = min(max(0.2 * length, 0.007), 0.075)
        matrix = bone.matrix_local
        base = len(verts)
        for y, w in ((0.0, width), (length, 0.7 * width)):
            for x, z in ((-w, -w), (w, -w), (w, w), (-w, w)):
                verts.append(matrix @ Vector((x, y, z)))
        faces += [(base + a, base + b, base + c, base + d) for a, b, c, d in
                  ((0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0))]
        groups.append((bone.name, list(range(base, base + 8))))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in verts], [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    context.scene.collection.objects.link(obj)
    for bone_name, indices in groups:
        obj.vertex_groups.new(name=bone_name).add(indices, 1.0, "REPLACE")
    modifier = obj.modifiers.new("imucap", "ARMATURE")
    modifier.object = armature
    obj.parent = armature
    return obj
