"""Building blocks for the Blender tier's test scenes (bpy only; the 4.x / 5.x differences live here)."""

from __future__ import annotations

import bpy

V5 = bpy.app.version >= (5, 0, 0)


def cycles_scene(size: tuple[int, int]):
    """Factory settings, an empty scene rendering with Cycles on the CPU at ``size`` (W, H), 100 %."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    return scene


def node_material(name: str):
    """A new node material (``use_nodes`` is always on, and deprecated, from 5.0)."""
    mat = bpy.data.materials.new(name)
    if not V5:
        mat.use_nodes = True
    return mat


def principled_material(name: str, colour, *, roughness: float | None = None):
    """A Principled BSDF material of linear RGB ``colour``."""
    mat = node_material(name)
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    if roughness is not None:
        bsdf.inputs["Roughness"].default_value = roughness
    return mat


def world(name: str, colour, strength: float = 1.0):
    """A world of one background colour; set as the scene's."""
    sky = bpy.data.worlds.new(name)
    if not V5:
        sky.use_nodes = True
    background = sky.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (*colour, 1.0)
    background.inputs["Strength"].default_value = strength
    bpy.context.scene.world = sky
    return sky


def compositor_tree(scene, name: str, *, cleared: bool = False):
    """The scene's compositor node tree, made for 5.x (a node group) or 4.x (``scene.node_tree``)."""
    if V5:
        tree = bpy.data.node_groups.new(name, "CompositorNodeTree")
        scene.compositing_node_group = tree
        return tree
    scene.use_nodes = True
    tree = scene.node_tree
    if cleared:
        for node in list(tree.nodes):
            tree.nodes.remove(node)
    return tree
