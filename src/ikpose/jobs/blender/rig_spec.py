"""A skeleton and a pose as the armature Blender builds (the JSON spec of ``bl_common``).

* **Rest frames.** Blender's bone Y axis runs head -> tail. Each bone's rest frame ``B`` is its
  ASF axis frame ``C`` with the axes permuted (and signs flipped, keeping it a rotation) so
  that ``B``'s Y axis is the ``C`` axis nearest the bone's direction: the bone's local axes
  are the ASF joint axes, and each ASF rotation dof is a rotation about one Blender axis
  (:attr:`BoneFrame.axis_of`). The tail is ``head + length * B_y``, so a bone whose direction
  is not along one of its ``C`` axes points a little off (CMU feet by ~20 degrees); its
  children's heads are where ikpose puts them all the same (bones are not connected).
* **Dofs as locks, limits as IK limits.** Blender axes without a dof are locked for IK; an
  ASF limit becomes the IK limit of its axis (sign-flipped where the axis is), widened to
  include 0 where it does not (Blender's IK limits run -180..0 and 0..180 degrees).
* **Pose.** Each bone's basis rotation is ``B^T (C M C^-1) B``; the root's location moves it
  from the rest position. Lengths are times ``scale``.
* **IK handles.** A limb (:func:`ikpose.core.limbs.limbs`) gets a locked *tip* bone
  ``<effector>.ik`` carrying the IK constraint; its chain runs up to the limb chain's topmost
  bone with dofs (:func:`ikpose.core.limbs.limb_chain`). A leg or arm with a preferred bend is
  rigged as animators rig them: a two-bone chain (thigh and shin, upper arm and forearm; the
  clavicle is turned by hand) whose tip's tail is the ankle (wrist), the end of the bend bone,
  and the foot (hand) below copies the target's rotation (``follow``; the target starts at the
  foot's own turn), so moving the target moves the ankle and turning it turns the foot.
  Other handles (the DCC comparison's chains) end at the effector's end, the point ikpose
  moves. The pole target sits off the knee (elbow) on the side the limb bends in the pose, or
  for a straight limb the side its preferred angle bends it to (:mod:`ikpose.posing.preferred`:
  into a one-sided range, else knee forward and elbow back), as the app's automatic poles do.
* **Natural bends** (:mod:`.rig_bends`): each handle's knee (elbow) IK limit stops at straight
  on the side away from its preferred bend, and a straight limb starts Blender's IK from a
  small bend toward it (``ik_start``: basis rotations that replace the pose's for IK; its pole
  angle is fitted with the limb at its preferred bend, ``ik_fit``), so a foot moved forward
  and up folds the knee forward from the rest pose too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import Limb, limb_chain, limbs
from ikpose.core.rotations import axis_angle_matrix
from ikpose.core.skeleton import DofKind, Pose, Skeleton
from ikpose.jobs.blender.rig_bends import NaturalBend, ik_start, natural_bend, natural_limit

#: a bone shorter than this fraction of the height is drawn this long (Blender drops zero-length bones)
MIN_BONE = 0.02


@dataclass(frozen=True)
class BoneFrame:
    """A bone's Blender rest frame ``B (3, 3)`` (columns x, y, z) and, for each ASF axis
    k = 0, 1, 2 of ``C``, the Blender axis it is and its sign: ``B[:, axis_of[k]] =
    sign_of[k] * C[:, k]``."""

    B: np.ndarray
    axis_of: tuple[int, int, int]
    sign_of: tuple[float, float, float]


def bone_frame(C: np.ndarray, direction: np.ndarray) -> BoneFrame:
    """The permutation of ``C``'s axes whose Y is nearest ``direction`` (see module doc)."""
    d = np.asarray(direction, float)
    dots = C.T @ d
    k = int(np.argmax(np.abs(dots))) if np.linalg.norm(d) > 0 else 1
    sy = 1.0 if dots[k] >= 0 or np.linalg.norm(d) == 0 else -1.0
    i, j = [a for a in range(3) if a != k]
    bx, by = C[:, i], sy * C[:, k]
    bz = np.cross(bx, by)
    sz = 1.0 if bz @ C[:, j] > 0 else -1.0
    B = np.stack([bx, by, sz * C[:, j]], axis=1)
    axis_of, sign_of = [0, 0, 0], [1.0, 1.0, 1.0]
    for a, (blender_axis, s) in ((i, (0, 1.0)), (k, (1, sy)), (j, (2, sz))):
        axis_of[a], sign_of[a] = blender_axis, s
    return BoneFrame(B, tuple(axis_of), tuple(sign_of))


def local_rotations(skel: Skeleton, dofs: np.ndarray) -> np.ndarray:
    """Each bone's rotation relative to its parent, ``C M C^-1`` ``(n_bones, 3, 3)``."""
    lay = skel.layout
    out = np.tile(np.eye(3), (skel.n_bones, 1, 1))
    for slot in range(3):
        d = lay.rot_slot_dof[:, slot]
        has = d >= 0
        if np.any(has):
            r = axis_angle_matrix(lay.rot_slot_axis[has, slot], np.asarray(dofs)[d[has]])
            out[has] = r @ out[has]
    return out


def quaternion(m: np.ndarray) -> list[float]:
    """``[w, x, y, z]`` of a rotation matrix (Shepperd's method)."""
    m = np.asarray(m, float)
    t = np.trace(m)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    return [float(v) for v in q]


def rest_geometry(skel: Skeleton):
    """Bone starts and ends ``(n_bones, 3)`` with every rotation zero (Blender's rest pose):
    the root at its rest position, unturned."""
    zero = Pose(np.array(skel.rest.root_translation, float), np.zeros(skel.n_dofs))
    fk = forward_kinematics(skel, zero)
    return np.asarray(fk.starts), np.asarray(fk.ends)


def frames(skel: Skeleton) -> list[BoneFrame]:
    """Every bone's :class:`BoneFrame`."""
    return [bone_frame(skel.C[b], skel.directions[b] if skel.lengths[b] > 0 else np.zeros(3))
            for b in range(skel.n_bones)]


def dof_axes(skel: Skeleton, b: int, frame: BoneFrame) -> list[tuple[int, int, float]]:
    """``(dof index, Blender axis, sign)`` of each rotation dof of bone ``b``."""
    sl = skel.dof_slice(b)
    out = []
    for d in range(sl.start, sl.stop):
        k = DofKind(int(skel.layout.kind[d]))
        if k.is_rotation:
            out.append((d, frame.axis_of[k.axis], frame.sign_of[k.axis]))
    return out


def _bones(skel: Skeleton, fr: list[BoneFrame], scale: float, warnings: list[str],
           natural: dict[int, NaturalBend] | None = None) -> list[dict]:
    starts, _ = rest_geometry(skel)
    out = []
    min_len = MIN_BONE * skel.height
    for b in range(skel.n_bones):
        f = fr[b]
        length = max(float(skel.lengths[b]), min_len)
        locks = [True, True, True]
        limits: list = [None, None, None]
        for d, axis, sign in dof_axes(skel, b, f):
            locks[axis] = False
            lo, hi = sorted((sign * skel.limits[d, 0], sign * skel.limits[d, 1]))
            if math.isfinite(lo) or math.isfinite(hi):
                bl_lo, bl_hi = max(min(lo, 0.0), -math.pi), min(max(hi, 0.0), math.pi)
                if (bl_lo, bl_hi) != (lo, hi):
                    warnings.append(f"{skel.dof_names()[d]}: limits {math.degrees(lo):.0f}..{math.degrees(hi):.0f} "
                                    f"deg widened to {math.degrees(bl_lo):.0f}..{math.degrees(bl_hi):.0f} (Blender's "
                                    "IK limits include 0)")
                limits[axis] = [bl_lo, bl_hi]
        if natural and b in natural:
            nb = natural[b]
            limits[nb.axis] = natural_limit(nb, limits[nb.axis])
            locks = [a != nb.axis for a in range(3)]  # a hinge for IK (FK still turns it freely)
        head = starts[b] * scale
        out.append({"name": skel.names[b], "parent": skel.names[int(skel.parents[b])] if b else None,
                    "head": head.tolist(), "tail": (head + length * scale * f.B[:, 1]).tolist(),
                    "z_axis": f.B[:, 2].tolist(), "locks": locks, "limits": limits})
    return out


def pose_spec(skel: Skeleton, pose: Pose, fr: list[BoneFrame], scale: float) -> dict:
    """Blender pose basis for ``pose``: quaternions of ``B^T L B`` and the root's location."""
    loc = local_rotations(skel, pose.dofs)
    rot = {skel.names[b]: quaternion(fr[b].B.T @ loc[b] @ fr[b].B)
           for b in range(skel.n_bones) if skel.layout.start[b + 1] > skel.layout.start[b]}
    t = (np.asarray(pose.root_translation, float) - skel.rest.root_translation) * scale
    return {"root_location": (fr[0].B.T @ t).tolist(), "rotations": rot}


def blender_chain(skel: Skeleton, limb_bones) -> list[int]:
    """A limb chain cut after its topmost bone with dofs (what Blender's chain_count counts)."""
    chain = [int(b) for b in limb_bones]
    with_dofs = [i for i, b in enumerate(chain) if skel.layout.start[b + 1] > skel.layout.start[b]]
    return chain[: with_dofs[-1] + 1] if with_dofs else []


@dataclass(frozen=True)
class Handle:
    """An IK handle: ``name``, the ``effector`` bone, its Blender ``chain`` (bones from the
    effector up, :func:`blender_chain`) and the ``mid`` (bend) bone or -1."""

    name: str
    effector: int
    chain: tuple[int, ...]
    mid: int = -1


def limb_handles(skel: Skeleton, limb_list: list[Limb]) -> list[Handle]:
    """One handle per limb, its chain the limb chain (:func:`ikpose.core.limbs.limb_chain`)."""
    out = []
    for limb in limb_list:
        chain = blender_chain(skel, limb_chain(skel, limb.effector))
        if chain:
            out.append(Handle(limb.name, limb.effector, tuple(chain), limb.mid))
    return out


def _preferred_bend(skel: Skeleton, pose: Pose, h: Handle) -> np.ndarray | None:
    """Unit direction, across the limb, its knee (elbow) points to: the posing layer's
    (:func:`ikpose.posing.poles.pole_side`: the bend it has, else its preferred bend)."""
    from ikpose.posing.poles import pole_side
    from ikpose.posing.preferred import bend_for

    bend = bend_for(skel, h.effector) if h.mid >= 0 else None
    if bend is None or bend.lower != h.mid:
        return None
    return pole_side(skel, pose, bend)


def _is_straight(skel: Skeleton, fk, h: Handle) -> bool:
    """Whether the handle's bend joint lies on the line from the chain's top to its end."""
    if h.mid < 0:
        return False
    top, knee, end = fk.starts[h.chain[-1]], fk.starts[h.mid], fk.ends[h.mid]
    axis = end - top
    n = float(np.linalg.norm(axis))
    if n == 0:
        return False
    off = (knee - top) - ((knee - top) @ axis / n) * axis / n
    return float(np.linalg.norm(off)) < 1e-3 * skel.height


def natural_bends(skel: Skeleton, fr: list[BoneFrame], handles: list[Handle]) -> dict[int, NaturalBend]:
    """The :class:`~.rig_bends.NaturalBend` of each handle's bend bone that has one, by bone."""
    out = {}
    for h in handles:
        nb = natural_bend(skel, h.effector, h.mid, fr[h.mid].axis_of, fr[h.mid].sign_of) if h.mid >= 0 else None
        if nb is not None:
            out[h.mid] = nb
    return out


def ik_spec(skel: Skeleton, pose: Pose, fr: list[BoneFrame], scale: float, handles: list[Handle], *,
            poles: bool = True, warnings: list[str] | None = None,
            natural: dict[int, NaturalBend] | None = None) -> tuple[list[dict], list[dict]]:
    """The tip bones (one per effector) and IK constraints of ``handles`` (see module doc)."""
    fk = forward_kinematics(skel, pose)
    _, rest_ends = rest_geometry(skel)
    names = set(skel.names)
    tip_of: dict[int, str] = {}
    tips, iks = [], []
    for h in handles:
        e = h.effector
        # a limb with a natural bend is solved to its ankle (wrist); the foot (hand) below copies the target's turn
        ankle = natural is not None and h.mid in natural
        at = h.mid if ankle else e
        chain = h.chain[h.chain.index(h.mid): h.chain.index(natural[h.mid].bend.upper) + 1] if ankle else h.chain
        if at not in tip_of:
            tip = f"{skel.names[e]}.ik"
            while tip in names:
                tip += "_"
            names.add(tip)
            tip_of[at] = tip
            f = fr[at]
            tip_len = max(0.25 * float(skel.lengths[e]), 0.5 * MIN_BONE * skel.height) * scale
            end = rest_ends[at] * scale
            tips.append({"name": tip, "parent": skel.names[at], "head": (end - tip_len * f.B[:, 1]).tolist(),
                         "tail": end.tolist(), "z_axis": f.B[:, 2].tolist(), "locks": [True, True, True],
                         "limits": [None, None, None]})
        if warnings is not None and not ankle and _is_straight(skel, fk, h):
            warnings.append(f"{h.name}: {skel.names[h.mid]} is straight in this pose; Blender's IK cannot tell "
                            "from a straight limb which way it bends (bend it a little before exporting)")
        pole = None
        bend = _preferred_bend(skel, pose, h) if poles else None
        if bend is not None:
            reach = float(sum(skel.lengths[b] for b in h.chain))
            pole = ((fk.starts[h.mid] + 0.5 * reach * bend) * scale).tolist()
        below = [b for b in h.chain[: h.chain.index(h.mid)] if int(skel.parents[b]) == h.mid] if ankle else []
        iks.append({"name": h.name, "effector": skel.names[e], "bone": tip_of[at],
                    "chain_count": len(chain) + 1, "chain": [skel.names[b] for b in chain],
                    "target": (fk.ends[at] * scale).tolist(), "pole": pole,
                    "mid": skel.names[h.mid] if h.mid >= 0 else None,
                    "follow": skel.names[below[0]] if below else None})
    return tips, iks


def rig_spec(skel: Skeleton, pose: Pose | None = None, *, scale: float = 1.0, handles: list[Handle] | None = None,
             poles: bool = True, name: str | None = None) -> dict:
    """The armature spec of ``skel`` in ``pose`` (default rest) with IK ``handles`` (default:
    both legs and both arms, :func:`ikpose.core.limbs.limbs`)."""
    pose = skel.rest_pose() if pose is None else pose
    if handles is None:
        handles = limb_handles(skel, [m for m in limbs(skel) if m.kind in ("leg", "arm")])
    fr = frames(skel)
    warnings: list[str] = []
    natural = natural_bends(skel, fr, handles)
    bones = _bones(skel, fr, scale, warnings, natural)
    tips, iks = ik_spec(skel, pose, fr, scale, handles, poles=poles, warnings=warnings, natural=natural)
    start, fit = ik_start(skel, pose, list(natural.values()))
    changed = sorted({skel.names[int(skel.layout.bone[d])] for d in np.flatnonzero(start.dofs != pose.dofs)})
    start_rot, fit_rot = pose_spec(skel, start, fr, scale)["rotations"], pose_spec(skel, fit, fr, scale)["rotations"]
    spec = {"name": _cut_bytes(name or skel.name or "ikpose", BLENDER_NAME_BYTES), "bones": bones + tips,
            "pose": pose_spec(skel, pose, fr, scale),
            "ik_start": {n: start_rot[n] for n in changed}, "ik_fit": {n: fit_rot[n] for n in changed},
            "ik": iks, "scale": scale, "height": skel.height * scale, "warnings": warnings}
    return _fit_names(spec)


#: Blender cuts the names of its bones and objects to 63 bytes (UTF-8)
BLENDER_NAME_BYTES = 63


def _cut_bytes(name: str, limit: int) -> str:
    data = name.encode("utf-8")
    return name if len(data) <= limit else data[:limit].decode("utf-8", "ignore")


def blender_names(names) -> dict[str, str]:
    """``{name: Blender's name}`` for the names over :data:`BLENDER_NAME_BYTES` bytes: each cut
    and given a ``~N`` tag so that it stays unique among all ``names`` (Blender would cut
    them itself, silently, and two bones cut to one name would be one bone)."""
    taken = set(names)
    out: dict[str, str] = {}
    for k, n in enumerate(names):
        if len(n.encode("utf-8")) <= BLENDER_NAME_BYTES:
            continue
        j = k
        while True:
            tag = f"~{j}"
            short = _cut_bytes(n, BLENDER_NAME_BYTES - len(tag)) + tag
            if short not in taken:
                break
            j += len(names)
        taken.add(short)
        out[n] = short
    return out


def _fit_names(spec: dict) -> dict:
    """The spec with every bone name Blender would cut renamed (:func:`blender_names`); the
    originals go with the bones (``ikpose_name``, kept in the .blend as a custom property) and
    in ``spec["renamed"]`` (``{Blender's name: ikpose's}``) to map Blender's answers back."""
    rename = blender_names([b["name"] for b in spec["bones"]])
    spec["renamed"] = {v: k for k, v in rename.items()}
    if not rename:
        return spec

    def r(n):
        return rename.get(n, n) if n is not None else None

    for b in spec["bones"]:
        if b["name"] in rename:
            b["ikpose_name"] = b["name"]
        b["name"], b["parent"] = r(b["name"]), r(b["parent"])
    for key in ("ik_start", "ik_fit"):
        spec[key] = {r(k): v for k, v in spec[key].items()}
    spec["pose"]["rotations"] = {r(k): v for k, v in spec["pose"]["rotations"].items()}
    for ik in spec["ik"]:
        ik["effector"], ik["bone"], ik["mid"] = r(ik["effector"]), r(ik["bone"]), r(ik.get("mid"))
        ik["follow"] = r(ik.get("follow"))
        ik["chain"] = [r(n) for n in ik["chain"]]
    shown = ", ".join(f"{k[:30]!r}... -> {v!r}" for k, v in list(rename.items())[:3])
    spec["warnings"].append(f"{len(rename)} bone name{'s' if len(rename) > 1 else ''} over Blender's "
                            f"{BLENDER_NAME_BYTES}-byte limit renamed ({shown}{', ...' if len(rename) > 3 else ''}); "
                            "each renamed bone keeps its ikpose name in the custom property 'ikpose_name'")
    return spec
