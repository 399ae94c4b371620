"""Blender as a client and as the DCC the report compares against, run headless.

ikpose side (numpy): :mod:`.runner` (find Blender, run one of the Blender-side scripts with
a JSON payload and a timeout, read its JSON result, :class:`~.runner.BlenderError` when it
fails), :mod:`.rig_spec` (a skeleton and pose as the armature Blender builds), :mod:`.rig`
(``.blend`` rig export), :mod:`.bvh_check` (import BVH files into Blender and read back every
joint's position).

Blender side (``bl_*.py``, run by Blender's own Python: ``bpy`` and ``mathutils``, no numpy,
nothing from ikpose): :mod:`bl_common` (armature building, poses, IK, I/O), the scripts
``bl_bvh_positions``, ``bl_rig``, ``bl_rig_check`` and ``bl_dcc``.
"""
