"""Animation (no GL): keys on a timeline, constraints over frame ranges, layered edits of a
base clip, baked through the posing layer and the batched kernels.

The public API::

    from ikpose.anim import Animation, Key, Constraint, bake, load_animation, save_animation

    anim = Animation(skel, 120.0, 1, len(motion), base=motion,
                     constraints=(Constraint("plant", "lfoot", (10, 60), blend=6),))
    baked = bake(anim)           # baked.states (F, n_dofs + 3), baked.poses, baked.motion()
    baked.slips                  # per constraint: the largest distance from its target

Modules: model (Animation, Key, Constraint, checks), curves (interpolation), layers (keys over
the base), solve (constraints through posing + solve_batch), baking (bake), cache (the GUI's baked
frames, re-baked where an edit reaches), animfile (the JSON file).
"""

from __future__ import annotations

from ikpose.lazy import lazy_exports

_EXPORTS = {
    "Animation": "ikpose.anim.model",
    "Key": "ikpose.anim.model",
    "Constraint": "ikpose.anim.model",
    "ConstraintKind": "ikpose.anim.model",
    "Interpolation": "ikpose.anim.model",
    "bake": "ikpose.anim.baking",
    "Baked": "ikpose.anim.baking",
    "Slip": "ikpose.anim.baking",
    "BakeCache": "ikpose.anim.cache",
    "load_animation": "ikpose.anim.animfile",
    "save_animation": "ikpose.anim.animfile",
    "animation_json": "ikpose.anim.animfile",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
