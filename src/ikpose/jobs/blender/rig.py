"""``ikpose export SKEL --out RIG.blend``: the rig (see :mod:`.rig_spec`) built and saved by
Blender headless (``bl_rig``). The file is written beside the output under a temporary name
and renamed over it only when Blender has finished, so a failed run leaves nothing half-made;
the output policy is the atomic writer's (:func:`~ikpose.formats.textio.replaceable_target`:
a symlink written through, a read-only or non-regular file refused, an existing file's mode kept)."""

from __future__ import annotations

from pathlib import Path

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import WriteError
from ikpose.formats.textio import cut_name, replace_file, replaceable_target
from ikpose.jobs.blender.rig_spec import rig_spec
from ikpose.jobs.blender.runner import run_script


def export_rig(skel: Skeleton, pose: Pose | None, out, *, scale: float = 1.0, blender=None,
               timeout: float = 300.0) -> dict:
    """Write the rig of ``skel`` in ``pose`` to ``out`` (.blend). Returns Blender's report
    (``bones``, ``ik``, ``blender_version``) plus ``seconds`` and the spec's ``warnings``."""
    out = Path(out)
    target = replaceable_target(out)  # the output policy: a symlink is written through, never replaced
    spec = rig_spec(skel, pose, scale=scale)
    tmp = target.with_name(f".{cut_name(target.stem)}.partial{target.suffix}")
    try:
        res = run_script("rig", {"spec": spec, "out": str(tmp.resolve())}, blender=blender, timeout=timeout)
        if not tmp.is_file():
            raise WriteError(f"cannot write {out}: Blender did not save the file")
        try:
            replace_file(tmp, target)
        except OSError as exc:
            raise WriteError(f"cannot write {out}: {exc.strerror or exc}") from None
    finally:
        for leftover in (tmp, tmp.with_name(tmp.name + "1")):  # Blender's backup of an earlier file
            try:
                leftover.unlink()
            except OSError:
                pass
    res["seconds"] = res.pop("_seconds")
    res["warnings"] = list(spec["warnings"])
    for name, moved in (res.get("pole_fit") or {}).items():
        if moved is not None and moved > 1e-4 * spec["height"]:
            res["warnings"].append(f"{name}: Blender's IK limits (swing-twist, not the ASF's Euler ranges) do not hold "
                                   f"this pose exactly: at its saved target the limb settles up to {moved:.3g} units "
                                   f"({100 * moved / spec['height']:.2g}% of the height) away")
    return res
