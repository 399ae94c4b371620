"""Instanced skeleton renderer: octahedral bones, joint spheres, target markers,
a ground grid (line geometry fading with distance), a flat or gradient background
and a world-axes indicator.

All matrices are row-major numpy (4, 4) as produced by ``ikpose.render.camera``;
sizes are world units, so they must come from the skeleton's own scale
(:func:`default_bone_radii` derives sensible ones).

Longer than most modules: it is one GL object (programs, buffers, one ``draw``) with its
GLSL sources inline, which reads better whole than split.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ikpose.render.meshes import default_bone_radii, grid_lines, octahedral_bone, uv_sphere

_MESH_VS = """
#version 330
uniform mat4 u_vp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 i_x;
in vec3 i_y;
in vec3 i_z;
in vec3 i_t;
in vec4 i_color;
out vec3 v_pos;
out vec3 v_normal;
out vec4 v_color;
void main() {
    vec3 p = i_t + i_x * in_pos.x + i_y * in_pos.y + i_z * in_pos.z;
    // inverse-transpose of a matrix with orthogonal columns: columns / |column|^2
    v_normal = i_x * (in_normal.x / max(dot(i_x, i_x), 1e-30))
             + i_y * (in_normal.y / max(dot(i_y, i_y), 1e-30))
             + i_z * (in_normal.z / max(dot(i_z, i_z), 1e-30));
    v_pos = p;
    v_color = i_color;
    gl_Position = u_vp * vec4(p, 1.0);
}
"""

_MESH_FS = """
#version 330
uniform vec3 u_eye;
uniform vec3 u_light;     // unit, toward the key light
uniform float u_alpha;    // multiplies instance alpha
uniform int u_ortho;      // 1: u_eye is a view direction (toward the viewer), not a point
in vec3 v_pos;
in vec3 v_normal;
in vec4 v_color;
out vec4 f_color;
void main() {
    vec3 n = normalize(v_normal);
    vec3 V = u_ortho == 1 ? u_eye : normalize(u_eye - v_pos);
    if (dot(n, V) < 0.0) n = -n;
    float ndv = max(dot(n, V), 0.0);
    float key = max(dot(n, u_light), 0.0);
    float hemi = 0.5 + 0.5 * n.y;                       // sky above, ground below
    float rim = pow(1.0 - ndv, 3.0);
    float spec = pow(max(dot(reflect(-u_light, n), V), 0.0), 40.0);
    vec3 base = v_color.rgb;
    vec3 c = base * (0.16 + 0.14 * hemi + 0.50 * key + 0.32 * ndv)
           + vec3(0.10) * spec + vec3(0.16, 0.17, 0.20) * rim;
    f_color = vec4(c, v_color.a * u_alpha);
}
"""

_BG_VS = """
#version 330
out float v_t;
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_t = p.y * 0.5 + 0.5;
    gl_Position = vec4(p, 1.0, 1.0);
}
"""

_BG_FS = """
#version 330
uniform vec3 u_top;
uniform vec3 u_bottom;
in float v_t;
out vec4 f_color;
void main() { f_color = vec4(mix(u_bottom, u_top, clamp(v_t, 0.0, 1.0)), 1.0); }
"""

_GRID_VS = """
#version 330
uniform mat4 u_vp;
in vec3 in_pos;
in vec4 in_color;
out vec3 v_world;
out vec4 v_color;
void main() {
    v_world = in_pos;
    v_color = in_color;
    gl_Position = u_vp * vec4(in_pos, 1.0);
}
"""

_GRID_FS = """
#version 330
uniform vec3 u_centre;   // x, grid_y, z
uniform float u_extent;
in vec3 v_world;
in vec4 v_color;
out vec4 f_color;
void main() {
    float r = length(v_world.xz - u_centre.xz) / u_extent;
    f_color = vec4(v_color.rgb, v_color.a * (1.0 - smoothstep(0.35, 1.0, r)));
}
"""

_FLOATS = 16  # per instance: x(3) y(3) z(3) t(3) color(4)


def _as_colors(c, n: int, default) -> np.ndarray:
    if c is None:
        c = default
    c = np.asarray(c, dtype=np.float32)
    if c.ndim == 1:
        c = np.broadcast_to(c, (n, c.shape[0]))
    if c.shape[1] == 3:
        c = np.c_[c, np.ones(n, np.float32)]
    return np.ascontiguousarray(c[:n], dtype=np.float32)


def bone_instances(starts, ends, radii, colors) -> np.ndarray:
    """Instance rows (k, 16) for the non-degenerate bones: basis columns x, y, z
    (y = start->end, x/z scaled by radius, minimal-twist rotation of +y onto the
    bone direction), translation and colour. Zero-length bones are skipped."""
    s = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    e = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(s),))
    v = e - s
    L = np.linalg.norm(v, axis=1)
    size = max(float(np.abs(s).max(initial=0.0)), float(np.abs(e).max(initial=0.0)), 1e-30)
    keep = L > 1e-9 * size
    v, L, s, r, colors = v[keep], L[keep], s[keep], r[keep], colors[keep]
    d = v / L[:, None]
    # Rodrigues rotation taking +y to d: R = I + K + K^2 / (1 + c), k = y x d, c = d_y
    kx, kz, c = d[:, 2], -d[:, 0], d[:, 1]
    flip = c < -1.0 + 1e-9
    inv = 1.0 / np.where(flip, 1.0, 1.0 + c)
    # columns of R for x and z (y column is d itself)
    # K = [[0,-kz,0],[kz,0,-kx],[0,kx,0]] with ky = 0
    col_x = np.stack([1.0 - kz * kz * inv, kz, kx * kz * inv], axis=1)
    col_z = np.stack([kx * kz * inv, -kx, 1.0 - kx * kx * inv], axis=1)
    col_x[flip] = (1.0, 0.0, 0.0)
    col_z[flip] = (0.0, 0.0, -1.0)
    out = np.empty((len(d), _FLOATS), np.float32)
    out[:, 0:3] = col_x * r[:, None]
    out[:, 3:6] = v
    out[:, 6:9] = col_z * r[:, None]
    out[:, 9:12] = s
    out[:, 12:16] = colors
    return out


def sphere_instances(centres, radii, colors) -> np.ndarray:
    """Instance rows (k, 16) for spheres at ``centres`` (k, 3)."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(c),))
    out = np.zeros((len(c), _FLOATS), np.float32)
    out[:, 0] = r
    out[:, 4] = r
    out[:, 8] = r
    out[:, 9:12] = c
    out[:, 12:16] = colors
    return out


class _Instanced:
    """A mesh plus a growable per-instance buffer (written, not re-created, per frame)."""

    def __init__(self, ctx, prog, mesh_vbo, vertex_count, capacity=64, ibo=None):
        self.ctx, self.prog, self.mesh_vbo, self.vertex_count = ctx, prog, mesh_vbo, vertex_count
        self.ibo = ibo
        self.capacity = 0
        self.buf = self.vao = None
        self.count = 0
        self._grow(capacity)

    def _grow(self, capacity):
        if self.vao is not None:
            self.vao.release()
            self.buf.release()
        self.capacity = capacity
        self.buf = self.ctx.buffer(reserve=capacity * _FLOATS * 4, dynamic=True)
        self.vao = self.ctx.vertex_array(
            self.prog,
            [
                (self.mesh_vbo, "3f 3f", "in_pos", "in_normal"),
                (self.buf, "3f 3f 3f 3f 4f/i", "i_x", "i_y", "i_z", "i_t", "i_color"),
            ],
            index_buffer=self.ibo,
            index_element_size=4,
        )

    def update(self, rows: np.ndarray) -> None:
        self.count = len(rows)
        if self.count > self.capacity:
            self._grow(max(self.count, 2 * self.capacity))
        if self.count:
            self.buf.write(np.ascontiguousarray(rows, dtype=np.float32).tobytes())

    def render(self) -> None:
        if self.count:
            self.vao.render(moderngl.TRIANGLES, vertices=self.vertex_count, instances=self.count)

    def release(self) -> None:
        self.vao.release()
        self.buf.release()


class SkeletonRenderer:
    """Draws skeletons with one instanced draw call per mesh type.

    Create once per GL context; call :meth:`draw` every frame (any number of times,
    e.g. once per viewport or once more with ``ghost=True`` for an overlay).
    """

    BONE_COLOR = (0.78, 0.80, 0.84, 1.0)
    JOINT_COLOR = (0.93, 0.93, 0.95, 1.0)
    BACKGROUND = (0.155, 0.160, 0.172)

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.mesh_prog = ctx.program(vertex_shader=_MESH_VS, fragment_shader=_MESH_FS)
        self.bg_prog = ctx.program(vertex_shader=_BG_VS, fragment_shader=_BG_FS)
        self.grid_prog = ctx.program(vertex_shader=_GRID_VS, fragment_shader=_GRID_FS)
        bp, bn = octahedral_bone()
        sp, sn, si = uv_sphere(18, 10, indexed=True)
        self.bone_vbo = ctx.buffer(np.c_[bp, bn].astype(np.float32).tobytes())
        self.sphere_vbo = ctx.buffer(np.c_[sp, sn].astype(np.float32).tobytes())
        self.sphere_ibo = ctx.buffer(si.tobytes())
        nb, ns = len(bp), len(si)
        ib = self.sphere_ibo
        self.bones = _Instanced(ctx, self.mesh_prog, self.bone_vbo, nb)
        self.joints = _Instanced(ctx, self.mesh_prog, self.sphere_vbo, ns, ibo=ib)
        self.markers = _Instanced(ctx, self.mesh_prog, self.sphere_vbo, ns, 16, ibo=ib)
        self.axes_bones = _Instanced(ctx, self.mesh_prog, self.bone_vbo, nb, 3)
        self.axes_balls = _Instanced(ctx, self.mesh_prog, self.sphere_vbo, ns, 4, ibo=ib)
        self.bg_vao = ctx.vertex_array(self.bg_prog, [])
        self.grid_buf = ctx.buffer(reserve=4096 * 28, dynamic=True)
        self.grid_vao = ctx.vertex_array(self.grid_prog, [(self.grid_buf, "3f 4f", "in_pos", "in_color")])
        self._grid_key = None
        self._grid_count = 0
        self._axes_static()

    def _axes_static(self) -> None:
        eye = np.eye(3)
        col = np.array([[0.90, 0.33, 0.33, 1], [0.45, 0.80, 0.35, 1], [0.35, 0.55, 0.95, 1]], np.float32)
        self.axes_bones.update(bone_instances(np.zeros((3, 3)), eye * 0.78, 0.09, col))
        balls = np.r_[eye * 0.86, [[0, 0, 0]]]
        self.axes_balls.update(sphere_instances(balls, [0.14, 0.14, 0.14, 0.09],
                                                np.r_[col, [[0.8, 0.8, 0.8, 1]]]))

    # ------------------------------------------------------------------------
    def draw(
        self,
        view: np.ndarray,
        proj: np.ndarray,
        starts: np.ndarray,
        ends: np.ndarray,
        bone_colors=None,
        *,
        bone_radius=None,
        joint_radius=None,
        joint_colors=None,
        markers=None,
        grid_y: float | None = None,
        grid_extent: float | None = None,
        grid_spacing: float | None = None,
        grid_centre=None,
        show_axes: bool = True,
        light_dir=None,
        ghost: bool = False,
        ghost_alpha: float = 0.35,
        viewport=None,
        clear: bool = True,
        background=None,
        framebuffer: moderngl.Framebuffer | None = None,
    ) -> None:
        """Draw one skeleton (+ markers, grid, axes) into ``framebuffer`` (default: the
        bound one, ``ctx.fbo``).

        view, proj: (4, 4) row-major world->camera and projection.
        starts, ends: (n, 3) bone segments; bone i is drawn from starts[i] to ends[i]
            (zero-length bones get only a joint sphere).
        bone_colors: (n, 4) or (4,) RGBA floats in [0, 1] (default light grey).
        bone_radius: (n,) or float, widest radius; None -> :func:`default_bone_radii`.
        joint_radius: (n,) or float; a sphere sits at every bone end, and at each start
            that is no bone's end (roots). None -> 0.55 x bone radius.
        joint_colors: (n, 4) or (4,) or None (light grey); the sphere at bone i's end
            (or root start) uses row i.
        markers: (positions (m, 3), colors (m, 4), radius float or (m,)) or None; drawn
            lit, plus a faint see-through pass where hidden behind bones.
        grid_y: ground height (None: no grid); grid_extent (half size, default 2.5x the
            skeleton's size) and grid_spacing (default a "nice" 1/2/5 x 10^k step of
            about 1/10 of the size); grid_centre (x, z), default the skeleton's centre
            snapped to the spacing.
        show_axes: world-axes gizmo in the viewport's bottom-left corner (x red,
            y green, z blue, ball at each positive tip).
        light_dir: (3,) world direction toward the key light; None -> from the
            camera's upper left, so lighting follows the view.
        ghost: draw the skeleton semi-transparent (alpha x ghost_alpha, blending on,
            depth writes off) for an overlay; colours with alpha < 1 also draw this
            way. Use with ``clear=False``.
        viewport: (x, y, w, h) in framebuffer pixels, GL convention (origin at the
            bottom-left); default the whole framebuffer.
        clear: clear the viewport's colour and depth to ``background``: an RGB
            triple (flat, default dark grey) or (top_rgb, bottom_rgb) for a vertical
            gradient (one extra full-viewport pass; about 3-10 ms on llvmpipe).
        """
        ctx = self.ctx
        fbo = framebuffer if framebuffer is not None else ctx.fbo
        if viewport is None:
            viewport = (0, 0, *fbo.size)
        viewport = tuple(int(v) for v in viewport)
        fbo.use()
        ctx.viewport = viewport
        view = np.asarray(view, dtype=np.float64)
        proj = np.asarray(proj, dtype=np.float64)
        vp = proj @ view
        rot = view[:3, :3]
        eye = -rot.T @ view[:3, 3]

        s = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
        e = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
        n = len(s)
        pts = np.concatenate([s, e]) if n else np.zeros((1, 3))
        lo, hi = pts.min(0), pts.max(0)
        size = float(np.linalg.norm(hi - lo)) or 1.0
        radii = default_bone_radii(s, e) if bone_radius is None else np.broadcast_to(
            np.asarray(bone_radius, np.float64), (n,))
        jr = 0.55 * radii if joint_radius is None else np.broadcast_to(np.asarray(joint_radius, np.float64), (n,))
        bcol = _as_colors(bone_colors, n, self.BONE_COLOR)
        jcol = _as_colors(joint_colors, n, self.JOINT_COLOR)
        transparent = ghost or bool(n and (bcol[:, 3].min() < 1.0 or jcol[:, 3].min() < 1.0))

        self.bones.update(bone_instances(s, e, radii, bcol))
        # joints: every end, plus starts that coincide with no end (roots)
        if n:
            tol = 1e-7 * size
            d2 = ((s[:, None, :] - e[None, :, :]) ** 2).sum(-1) if n <= 2048 else None
            is_root = (d2.min(axis=1) > tol * tol) if d2 is not None else np.ones(n, bool)
            jc = np.r_[e, s[is_root]]
            self.joints.update(sphere_instances(jc, np.r_[jr, jr[is_root]], np.r_[jcol, jcol[is_root]]))
        else:
            self.joints.update(np.zeros((0, _FLOATS), np.float32))
        if markers is not None and len(markers[0]):
            mpos = np.asarray(markers[0], np.float64).reshape(-1, 3)
            m = len(mpos)
            mcol = _as_colors(markers[1] if len(markers) > 1 else None, m, (1.0, 0.75, 0.2, 1.0))
            mr = markers[2] if len(markers) > 2 and markers[2] is not None else 0.02 * size
            self.markers.update(sphere_instances(mpos, mr, mcol))
        else:
            self.markers.update(np.zeros((0, _FLOATS), np.float32))

        if light_dir is None:
            light = rot.T @ np.array([-0.45, 0.75, 0.50])
        else:
            light = np.asarray(light_dir, np.float64)
        light = light / (np.linalg.norm(light) or 1.0)

        # ---- background
        if clear:
            bg = self.BACKGROUND if background is None else background
            if np.ndim(bg) == 1:  # flat: a plain clear (cheapest)
                fbo.clear(*bg[:3], 1.0, depth=1.0, viewport=viewport)
            else:  # (top_rgb, bottom_rgb) gradient: one full-viewport triangle
                top, bottom = bg
                fbo.clear(*bottom[:3], 1.0, depth=1.0, viewport=viewport)
                ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
                self.bg_prog["u_top"].value = tuple(float(x) for x in top[:3])
                self.bg_prog["u_bottom"].value = tuple(float(x) for x in bottom[:3])
                self.bg_vao.render(moderngl.TRIANGLES, vertices=3)

        prog = self.mesh_prog
        prog["u_vp"].write(vp.T.astype(np.float32).tobytes())
        prog["u_eye"].value = tuple(eye)
        prog["u_light"].value = tuple(light)
        prog["u_ortho"].value = 0
        prog["u_alpha"].value = 1.0
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        ctx.depth_func = "<"
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA

        # ---- opaque pass
        ctx.disable(moderngl.BLEND)
        fbo.depth_mask = True
        if not transparent:
            self.bones.render()
            self.joints.render()
        self.markers.render()

        # ---- ground grid (blended over background, occluded by bones)
        if grid_y is not None:
            spacing = grid_spacing if grid_spacing else _nice_step(size / 10.0)
            extent = grid_extent if grid_extent else max(2.5 * size, 10 * spacing)
            if grid_centre is None:
                mid = (lo + hi) / 2.0
                grid_centre = np.round(mid[[0, 2]] / (5 * spacing)) * 5 * spacing
            self._update_grid(float(grid_y), float(extent), float(spacing), grid_centre)
            gp = self.grid_prog
            gp["u_vp"].write(vp.T.astype(np.float32).tobytes())
            gp["u_centre"].value = (float(grid_centre[0]), float(grid_y), float(grid_centre[1]))
            gp["u_extent"].value = float(extent)
            ctx.disable(moderngl.CULL_FACE)
            ctx.enable(moderngl.BLEND)
            fbo.depth_mask = False
            if self._grid_count:
                self.grid_vao.render(moderngl.LINES, vertices=self._grid_count)
            ctx.enable(moderngl.CULL_FACE)

        # ---- transparent skeleton
        ctx.enable(moderngl.BLEND)
        fbo.depth_mask = False
        if transparent:
            prog["u_alpha"].value = float(ghost_alpha) if ghost else 1.0
            self.bones.render()
            self.joints.render()
        # markers hidden behind bones: faint x-ray
        if self.markers.count:
            prog["u_alpha"].value = 0.3
            ctx.depth_func = ">"
            self.markers.render()
            ctx.depth_func = "<"
        prog["u_alpha"].value = 1.0
        fbo.depth_mask = True

        # ---- axes gizmo in the bottom-left corner
        if show_axes:
            self._draw_axes(rot, viewport, light)

        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE | moderngl.DEPTH_TEST)
        ctx.viewport = viewport

    GRID_MINOR = (0.40, 0.42, 0.45, 0.20)
    GRID_MAJOR = (0.50, 0.52, 0.56, 0.45)
    GRID_X_AXIS = (0.80, 0.32, 0.32, 0.85)  # the line z = 0, along world x
    GRID_Z_AXIS = (0.32, 0.48, 0.85, 0.85)  # the line x = 0, along world z

    def _update_grid(self, y: float, extent: float, spacing: float, centre) -> None:
        """(Re)build the grid lines only when their parameters change (no grid for sizes that
        are not finite positive numbers)."""
        if not all(np.isfinite([y, extent, spacing, centre[0], centre[1]])) or not (extent > 0 and spacing > 0):
            self._grid_key, self._grid_count = None, 0
            return
        while extent / spacing > 200 and np.isfinite(spacing * 5.0):  # keep the line count bounded
            spacing *= 5.0
        key = (y, extent, spacing, float(centre[0]), float(centre[1]))
        if key == self._grid_key:
            return
        pos = grid_lines(extent, spacing, y, (centre[0], centre[1]))
        k = len(pos) // 2
        along_z = np.abs(pos[0::2, 0] - pos[1::2, 0]) < 1e-12 * max(extent, 1e-30)  # constant x
        coord = np.where(along_z, pos[0::2, 0], pos[0::2, 2])
        idx = np.rint(coord / spacing).astype(np.int64)
        col = np.tile(np.asarray(self.GRID_MINOR, np.float32), (k, 1))
        col[idx % 5 == 0] = self.GRID_MAJOR
        col[(idx == 0) & along_z] = self.GRID_Z_AXIS
        col[(idx == 0) & ~along_z] = self.GRID_X_AXIS
        data = np.c_[pos, np.repeat(col, 2, axis=0)].astype(np.float32)
        if data.nbytes > self.grid_buf.size:
            self.grid_vao.release()
            self.grid_buf.release()
            self.grid_buf = self.ctx.buffer(reserve=2 * data.nbytes, dynamic=True)
            self.grid_vao = self.ctx.vertex_array(self.grid_prog, [(self.grid_buf, "3f 4f", "in_pos", "in_color")])
        self.grid_buf.write(data.tobytes())
        self._grid_key, self._grid_count = key, len(pos)

    def _draw_axes(self, rot: np.ndarray, viewport, light) -> None:
        ctx = self.ctx
        x, y, w, h = viewport
        side = int(np.clip(0.16 * min(w, h), 56, 120))
        if side >= min(w, h):
            return
        pad = max(4, side // 8)
        ctx.viewport = (x + pad, y + pad, side, side)
        # orthographic, rotation only; NDC depth squeezed into [-0.995, -0.985] so
        # the gizmo lands in front of the scene without clearing the depth buffer
        mvp = np.zeros((4, 4))
        mvp[0, :3] = rot[0] / 1.25
        mvp[1, :3] = rot[1] / 1.25
        mvp[2, :3] = -0.005 * rot[2]  # nearer the viewer (larger view z) -> smaller depth
        mvp[2, 3] = -0.99
        mvp[3, 3] = 1.0
        prog = self.mesh_prog
        prog["u_vp"].write(mvp.T.astype(np.float32).tobytes())
        prog["u_eye"].value = tuple(rot[2, :3])  # toward the viewer
        prog["u_ortho"].value = 1
        prog["u_alpha"].value = 1.0
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.axes_bones.render()
        self.axes_balls.render()
        prog["u_ortho"].value = 0

    def release(self) -> None:
        for obj in (self.bones, self.joints, self.markers, self.axes_bones, self.axes_balls):
            obj.release()
        for obj in (self.bg_vao, self.grid_vao, self.grid_buf, self.bone_vbo, self.sphere_vbo, self.sphere_ibo,
                    self.mesh_prog, self.bg_prog, self.grid_prog):
            obj.release()


def _nice_step(x: float) -> float:
    """Largest 1, 2 or 5 x 10^k not above ``x`` (x > 0)."""
    if not x > 0 or not math.isfinite(x):
        return 1.0
    k = math.floor(math.log10(x))
    base = 10.0 ** k
    for m in (5.0, 2.0, 1.0):
        if m * base <= x * (1 + 1e-9):
            return m * base
    return base
