"""``ikpose export SKEL --out RIG.blend``: the rig (see :mod:`.rig_spec`) built and saved by
Blender headless (``bl_rig``). Each file is written beside its output under a temporary name
and renamed over it only when Blender has finished, so a failed run leaves nothing half-made;
the output policy is the atomic writer's (:func:`~ikpose.formats.textio.replaceable_target`:
a symlink written through, a read-only or non-regular file refused, an existing file's mode
kept). :func:`export_rigs` saves many rigs in one Blender launch."""

from __future__ import annotations

from pathlib import Path

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import WriteError
from ikpose.formats.textio import cut_name, replace_file, replaceable_target
from ikpose.jobs.blender.rig_spec import rig_spec
from ikpose.jobs.blender.runner import run_script


def _partial(target: Path) -> Path:
    return target.with_name(f".{cut_name(target.stem)}.partial{target.suffix}")


def export_rigs(items, *, scale: float = 1.0, blender=None, timeout: float = 300.0) -> list[dict]:
    """Write each ``(skeleton, pose or None, out)`` of ``items`` as a rig (.blend) in one
    Blender launch. Returns Blender's report per rig (``bones``, ``ik``, ``blender_version``)
    plus ``seconds`` (the whole launch) and the spec's ``warnings``."""
    jobs = []
    for skel, pose, out in items:
        # the output policy: a symlink is written through (never replaced), a non-regular or read-only file refused
        jobs.append((replaceable_target(Path(out)), rig_spec(skel, pose, scale=scale)))
    try:
        res = run_script("rig", {"rigs": [{"spec": spec, "out": str(_partial(out).resolve())} for out, spec in jobs]},
                         blender=blender, timeout=timeout)
        for out, _ in jobs:
            if not _partial(out).is_file():
                raise WriteError(f"cannot write {out}: Blender did not save the file")
        for out, _ in jobs:
            try:
                replace_file(_partial(out), out)
            except OSError as exc:
                raise WriteError(f"cannot write {out}: {exc.strerror or exc}") from None
    finally:
        for out, _ in jobs:
            tmp = _partial(out)
            for leftover in (tmp, tmp.with_name(tmp.name + "1")):  # Blender's backup of an earlier file
                try:
                    leftover.unlink()
                except OSError:
                    pass
    reports = []
    for (_, spec), one in zip(jobs, res["rigs"], strict=True):
        one["seconds"] = res["_seconds"]
        one["warnings"] = list(spec["warnings"])
        for name, moved in (one.get("pole_fit") or {}).items():
            if moved is not None and moved > 1e-4 * spec["height"]:
                one["warnings"].append(f"{name}: Blender's IK limits (swing-twist, not the ASF's Euler ranges) do not "
                                       f"hold this pose exactly: at its saved target the limb settles up to "
                                       f"{moved:.3g} units ({100 * moved / spec['height']:.2g}% of the height) away")
        reports.append(one)
    return reports


def export_rig(skel: Skeleton, pose: Pose | None, out, *, scale: float = 1.0, blender=None,
               timeout: float = 300.0) -> dict:
    """Write the rig of ``skel`` in ``pose`` to ``out`` (.blend): :func:`export_rigs` of one."""
    return export_rigs([(skel, pose, out)], scale=scale, blender=blender, timeout=timeout)[0]
