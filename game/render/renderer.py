"""The scene renderer: sky, lit terrain and obstacles, shadowed spiders, gizmos, HUD.

One :meth:`Renderer.draw` per displayed frame.  The terrain and obstacle
meshes are rebuilt only when their ``ground_data.ground_key`` changes; the spiders
and markers are instanced from one VBO per unit mesh, re-filled every frame.
When the pipeline has a ``footprints`` system (``mods/footprints.py``) its
marks are drawn as dark ovals on the ground, one instanced draw for them all.
"""

from __future__ import annotations

import numpy as np
from OpenGL import GL

from arakne.game.render import geometry as geo
from arakne.game.render import scene, shaders
from arakne.game.render.camera import look_at, orthographic
from arakne.game.render.gl import InstanceBatch, InstancedMesh, Mesh, Program, ShadowMap

SUN_DIR = np.array([0.45, 0.70, 0.55]) / np.linalg.norm([0.45, 0.70, 0.55])
SUN_COL = np.array([1.00, 0.95, 0.86]) * 1.05
SKY_AMBIENT = np.array([0.50, 0.58, 0.72]) * 0.52
BOUNCE = np.array([0.35, 0.32, 0.26]) * 0.40
HORIZON = np.array([0.78, 0.85, 0.92])
ZENITH = np.array([0.33, 0.53, 0.82])
BELOW = np.array([0.55, 0.60, 0.64])
PLANE_RESOLUTION = 33
#: terrain tiles, in cells: the shadow lookup is drawn on the tiles a caster's shadow can reach only
TILE = 2
#: the flat plane's tiles (its cells are large)
PLANE_TILE = 1
#: terrain chunk side in cells (frustum culling, and which ground needs the shadow lookup)
CHUNK_CELLS = 16
#: a far chunk is drawn with one fan per LOD_BLOCK x LOD_BLOCK cells (``geometry.chunk_lod``) ...
LOD_BLOCK = 4
#: ... when such a block would be under this many pixels across on screen
LOD_PIXELS = 24.0
#: the coarser unit mesh (same shape and size) each mesh casts its shadow with
SHADOW_MESH = {"ball": "dot", "limb": "limb_lo"}


class Renderer:
    """Owns the GL resources; needs a current OpenGL 3.3 core context."""

    def __init__(self, quality: str = "auto", hud: bool = True, hud_size: int = 18):
        self.gl_renderer = (GL.glGetString(GL.GL_RENDERER) or b"").decode(errors="replace")
        self.software = is_software(self.gl_renderer)
        if quality == "auto":
            quality = "fast" if self.software else "high"
        self.quality = quality
        #: multisampling a window should use (the software rasteriser cannot afford it at 60 fps)
        self.samples = 4 if quality == "high" else 0
        self.shadow_taps = 4 if quality == "high" else 1
        shadow_size = 2048 if quality == "high" else 1024
        taps = self.shadow_taps if shadow_size else 0
        v = shaders.variant
        vs = v(shaders.STATIC_VS, SHADOW_TAPS=taps)
        self.ground = Program(vs, v(shaders.STATIC_FS, GRID=1, SHADOW_TAPS=taps))
        # the ground no shadow can reach (most of it): the same picture without the lookup,
        # which is most of a software rasteriser's cost per ground pixel
        self.ground_lit = Program(v(shaders.STATIC_VS, SHADOW_TAPS=0), v(shaders.STATIC_FS, GRID=1, SHADOW_TAPS=0))
        self.static = Program(vs, v(shaders.STATIC_FS, GRID=0, SHADOW_TAPS=taps))
        # obstacles no other caster's shadow reaches (a convex solid's lit faces cannot shadow themselves)
        self.static_lit = Program(v(shaders.STATIC_VS, SHADOW_TAPS=0), v(shaders.STATIC_FS, GRID=0, SHADOW_TAPS=0))
        self.static_depth = Program(shaders.STATIC_VS, shaders.DEPTH_FS)
        if quality == "high":  # per-pixel lighting: a GPU can afford it
            self.inst = Program(shaders.INSTANCED_VS, v(shaders.INSTANCED_FS, SHADOW_TAPS=taps))
        else:  # lit per vertex, one shadow tap per pixel: what a CPU rasteriser can fill
            self.inst = Program(shaders.INSTANCED_VERTEX_LIT_VS,
                                v(shaders.INSTANCED_VERTEX_LIT_FS, SHADOW_TAPS=min(taps, 1)))
        self.inst_depth = Program(shaders.INSTANCED_VS, shaders.DEPTH_FS)
        self.sky = Program(shaders.SKY_VS, shaders.SKY_FS)
        self.sky_vao = GL.glGenVertexArrays(1)
        # a software rasteriser shades vertices on one thread: its meshes are coarser
        fine = quality == "high"
        unit = {"sphere": geo.unit_sphere(12, 18) if fine else geo.unit_sphere(10, 14),
                "ball": geo.unit_sphere(5, 8) if fine else geo.unit_sphere(4, 7),
                "dot": geo.unit_sphere(3, 6), "speck": geo.unit_octahedron(), "limb": geo.unit_cylinder(10 if fine else 8, 0.72),
                "limb_lo": geo.unit_cylinder(4, 0.72), "tube": geo.unit_cylinder(6, 1.0),
                "box": geo.unit_box()}
        #: every instance of a frame (spiders, markers, gizmos) in one buffer, one upload
        self.batch = InstanceBatch({k: unit[k] for k in scene.MESHES})
        #: spiders drawn in the last frame (the others were outside the view)
        self.spiders_drawn = 0
        self.shadow = ShadowMap(shadow_size) if shadow_size else None
        self.hud = None
        if hud:
            from arakne.game.render.hud import Hud

            self.hud = Hud(hud_size)
        self.terrain_mesh: Mesh | None = None
        self.obstacle_mesh: Mesh | None = None
        self._terrain_key = None
        self._chunks = None
        self._tiles = None
        self._obstacle_key = None
        self._obstacle_boxes = (np.zeros((0, 3)), np.zeros((0, 3)))
        self._obstacle_ranges = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        #: terrain tiles drawn in the last frame with / without the shadow lookup, chunks drawn coarse
        self.ground_chunks = (0, 0, 0)
        self.grid = 0.0
        self.flat = True
        self.fog_density = 0.012
        self.terrain_rebuilds = 0
        self.obstacle_rebuilds = 0
        #: footprint decals drawn in the last frame (0 without a ``footprints`` system)
        self.footprint_instances = 0
        self.decal: Program | None = None  # made on the first frame with footprints
        self.decals: InstancedMesh | None = None

    # -- ground ------------------------------------------------------------------
    def sync_ground(self, terrain, obstacles) -> None:
        """(Re)build the terrain and obstacle meshes when they changed."""
        from arakne.systems.ground_data import ground_key
        from arakne.systems.terrain_gen import combine_meshes, mesh, obstacle_meshes

        key = ground_key(terrain)
        if key != self._terrain_key:
            heights = np.asarray(terrain.heights, np.float64)
            tile = TILE
            if heights.shape[0] < PLANE_RESOLUTION and np.ptp(heights) < 1e-9:
                # a flat plane: same surface, finer mesh (per-vertex fog needs vertices), finer
                # tiles (its cells are large)
                heights = np.full((PLANE_RESOLUTION, PLANE_RESOLUTION), float(heights.flat[0]))
                tile = PLANE_TILE
            v, tri, n = mesh(heights, terrain.size)
            col = geo.terrain_colours(v, n, terrain.size)
            sv, sn, sc, si = geo.terrain_skirt(heights, terrain.size)
            R = heights.shape[0]
            # chunks (culled, and drawn coarse from afar) of tiles (told apart by whether
            # a shadow can reach them): both contiguous in the buffer
            order, first, count, lo, hi, chunk = geo.tile_order(tri, v, R, cells=CHUNK_CELLS, tile=tile)
            n_chunks = int(chunk.max()) + 1
            c_lo, c_hi = np.full((n_chunks, 3), np.inf), np.full((n_chunks, 3), -np.inf)
            np.minimum.at(c_lo, chunk, lo)
            np.maximum.at(c_hi, chunk, hi)
            # the skirt is one more chunk (of one tile) at the end of the buffer
            skirt_lo, skirt_hi = sv.min(axis=0), sv.max(axis=0)
            lo, hi = np.vstack([lo, skirt_lo]), np.vstack([hi, skirt_hi])
            self._tiles = (np.append(first, len(order)), np.append(count, len(si)),
                           0.5 * (lo + hi), 0.5 * (hi - lo), np.append(chunk, n_chunks))
            self._chunks = (np.vstack([c_lo, skirt_lo]), np.vstack([c_hi, skirt_hi]))
            # each chunk's coarse version after them (its triangles seen from afar), block by
            # block; the blocks are tiles of their own (LOD_BLOCK cells: their boxes are those tiles')
            coarse = geo.chunk_lod(v, R, cells=CHUNK_CELLS, block=LOD_BLOCK, blocks=True)
            _, _, _, b_lo, b_hi, b_chunk = geo.tile_order(tri, v, R, cells=CHUNK_CELLS, tile=LOD_BLOCK)
            b_count = np.zeros(len(b_chunk), np.int64)
            for k, c in enumerate(coarse):
                if c is not None:
                    blocks = np.flatnonzero(b_chunk == k)
                    assert len(blocks) == len(c[1])
                    b_count[blocks] = 3 * c[1]
            at = len(order) + len(si)
            self._coarse = (at + np.concatenate([[0], np.cumsum(b_count)[:-1]]), b_count, 0.5 * (b_lo + b_hi),
                            0.5 * (b_hi - b_lo), b_chunk,
                            np.array([c is not None for c in coarse] + [False]))
            coarse = [c for c, _ in (x for x in coarse if x is not None)]
            self._cell = float(terrain.size) / (R - 1)
            idx = np.concatenate([order, si + len(v)] + [t.ravel() for t in coarse])
            v, n, col = np.concatenate([v, sv]), np.concatenate([n, sn]), np.concatenate([col, sc])
            if self.terrain_mesh is None:
                self.terrain_mesh = Mesh(v, n, idx, col)
            else:
                self.terrain_mesh.upload(v, n, idx, col)
            span = float(np.ptp(heights))
            self.flat = span < 1e-3
            self.grid = 1.0 if self.flat else 0.35
            self.fog_density = 0.55 / max(terrain.size, 10.0)
            self._terrain_key = key
            self.terrain_rebuilds += 1
        okey = ground_key(obstacles)
        if okey != self._obstacle_key:
            meshes = obstacle_meshes(obstacles)
            cols = [np.tile(np.array([*geo.OBSTACLE_COLOURS[m[3]], geo.MATTE], np.float32), (len(m[0]), 1))
                    for m in meshes]
            v, t, n = combine_meshes(meshes)
            c = np.concatenate(cols) if cols else np.zeros((0, 4), np.float32)
            lo = np.array([m[0].min(axis=0) for m in meshes], np.float64).reshape(-1, 3)
            hi = np.array([m[0].max(axis=0) for m in meshes], np.float64).reshape(-1, 3)
            self._obstacle_boxes = (0.5 * (lo + hi), 0.5 * (hi - lo))
            sizes = np.array([np.asarray(m[1]).size for m in meshes], np.int64)
            self._obstacle_ranges = (np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64), sizes)
            if self.obstacle_mesh is None:
                self.obstacle_mesh = Mesh(v, n, t, c)
            else:
                self.obstacle_mesh.upload(v, n, t, c)
            self._obstacle_key = okey
            self.obstacle_rebuilds += 1

    # -- matrices ----------------------------------------------------------------
    def light_matrix(self, focus, extent: float) -> np.ndarray:
        """Orthographic sun view-projection around ``focus``, snapped to shadow texels."""
        focus = np.asarray(focus, np.float64)
        view = look_at(focus + SUN_DIR * 80.0, focus, (0.0, 1.0, 0.0))
        proj = orthographic(-extent, extent, -extent, extent, 1.0, 200.0)
        vp = proj @ view
        if self.shadow is not None:
            half = self.shadow.size / 2.0
            o = vp @ np.array([0.0, 0.0, 0.0, 1.0])
            snapped = np.round(o[:2] * half) / half
            shift = np.eye(4)
            shift[0, 3], shift[1, 3] = snapped - o[:2]
            vp = shift @ vp
        return vp

    # -- footprints ----------------------------------------------------------------
    def sync_footprints(self, sim) -> int:
        """Fill the decal instances from the ``footprints`` system; returns how many."""
        rows = scene.footprints(sim)
        if rows is None:
            if self.decals is not None:
                self.decals.set_instances(np.zeros((0, geo.INSTANCE_FLOATS), np.float32))
            self.footprint_instances = 0
            return 0
        if self.decals is None:
            self.decal = Program(shaders.DECAL_VS, shaders.DECAL_FS)
            self.decals = InstancedMesh(*geo.unit_quad())
        self.decals.set_instances(rows)
        self.footprint_instances = len(rows)
        return self.footprint_instances

    def _draw_footprints(self, vp, eye) -> None:
        """The decals over the ground just drawn: multiplied into it, no depth writes."""
        if not self.footprint_instances:
            return
        GL.glDepthMask(GL.GL_FALSE)
        GL.glEnable(GL.GL_BLEND)
        GL.glBlendFunc(GL.GL_DST_COLOR, GL.GL_ZERO)
        GL.glEnable(GL.GL_POLYGON_OFFSET_FILL)
        GL.glPolygonOffset(-1.0, -4.0)
        self.decal.use()
        self.decal.set("u_vp", vp)
        self.decal.set("u_eye", eye)
        self.decal.set("u_fog_density", float(self.fog_density))
        self.decals.draw()
        GL.glDisable(GL.GL_POLYGON_OFFSET_FILL)
        GL.glDisable(GL.GL_BLEND)
        GL.glDepthMask(GL.GL_TRUE)

    # -- drawing -----------------------------------------------------------------
    def _shadow_table(self, solid, light_vp):
        """Where the shadow map holds casters (:func:`geometry.shadow_cover`), or None: all ground may be shadowed."""
        if self.shadow is None:
            return None
        if not self.flat and not self.software:  # the hills cast shadows too
            return None
        blocks = [b for k in scene.MESHES for b in solid[k] if len(b)]
        centre, half = geo.instance_boxes(np.concatenate(blocks)) if blocks else (np.zeros((0, 3)),) * 2
        oc, oh = self._obstacle_boxes
        # linear filtering reads the texels next to a point: three texels' margin
        margin = 6.0 / self.shadow.size
        self._obstacles_shaded = geo.shadowed_by_others(light_vp, oc, oh, centre, half, margin=margin)
        return geo.shadow_cover(light_vp, np.vstack([centre, oc]), np.vstack([half, oh]), margin=margin)

    def _lighting(self, prog: Program, vp, light_vp, eye, use_shadow: bool) -> None:
        prog.use()
        prog.set("u_vp", vp)
        prog.set("u_light_vp", light_vp)
        prog.set("u_eye", eye)
        prog.set("u_sun_dir", SUN_DIR)
        prog.set("u_sun_col", SUN_COL)
        prog.set("u_sky_col", SKY_AMBIENT)
        prog.set("u_bounce_col", BOUNCE)
        prog.set("u_fog_col", HORIZON)
        prog.set("u_fog_density", float(self.fog_density))
        prog.set("u_shadow", 1)
        if self.shadow is not None:
            prog.set("u_shadow_texel", 1.0 / self.shadow.size)

    def draw(self, sim, camera, width: int, height: int, *, fbo: int = 0, gizmos: bool = False,
             t: float | None = None, status=(), help=(), corner=()) -> None:
        """Draw one frame of ``sim`` seen by ``camera`` into framebuffer ``fbo``."""
        width, height = max(int(width), 1), max(int(height), 1)
        t = sim.t if t is None else t
        self.sync_ground(sim.terrain, sim.obstacles)
        vp = camera.view_proj(width, height)
        eye = camera.eye()
        extent = float(np.clip(camera.distance * 1.25, 8.0, 40.0))
        light_vp = self.light_matrix(camera.focus, extent)
        view = scene.View(vp, eye, float(camera.fovy), height, light_vp if self.shadow is not None else None)
        solid, lit, overlay, self.spiders_drawn = scene.build_parts(sim, t, gizmos, view)
        # per mesh the shadow casters first, then the rest: the main pass draws the
        # whole range in one call, the shadow pass only the casters
        self._casters = {k: sum(len(b) for b in solid[k]) for k in scene.MESHES}
        shadow_table = self._shadow_table(solid, light_vp)
        self.batch.upload({**{("solid", k): solid[k] + lit[k] for k in scene.MESHES},
                           **{("overlay", k): overlay[k] for k in scene.MESHES}})
        self.sync_footprints(sim)

        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthMask(GL.GL_TRUE)
        # shadow pass
        if self.shadow is not None:
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.shadow.fbo)
            GL.glViewport(0, 0, self.shadow.size, self.shadow.size)
            GL.glClear(GL.GL_DEPTH_BUFFER_BIT)
            GL.glDisable(GL.GL_CULL_FACE)
            GL.glEnable(GL.GL_POLYGON_OFFSET_FILL)
            GL.glPolygonOffset(1.5, 3.0)
            self.static_depth.use()
            self.static_depth.set("u_vp", light_vp)
            self.obstacle_mesh.draw()
            if not self.flat and not self.software:  # hills shadowing hills: worth it on a GPU only
                self.terrain_mesh.draw()
            self.inst_depth.use()
            self.inst_depth.set("u_vp", light_vp)
            # silhouettes in a shadow map: coarser meshes do, and their far sides alone
            # (a closed mesh's, or an open tube's, back faces cover its whole outline):
            # half the triangles to set up
            GL.glEnable(GL.GL_CULL_FACE)
            GL.glCullFace(GL.GL_FRONT)
            for k in scene.MESHES:
                self.batch.draw(("solid", k), limit=self._casters[k], mesh=SHADOW_MESH.get(k))
            GL.glCullFace(GL.GL_BACK)
            GL.glDisable(GL.GL_CULL_FACE)
            GL.glDisable(GL.GL_POLYGON_OFFSET_FILL)

        # main pass
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        GL.glViewport(0, 0, width, height)
        GL.glClearColor(*HORIZON, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glCullFace(GL.GL_BACK)
        GL.glFrontFace(GL.GL_CCW)
        if self.shadow is not None:
            GL.glActiveTexture(GL.GL_TEXTURE1)
            GL.glBindTexture(GL.GL_TEXTURE_2D, self.shadow.tex)
            GL.glActiveTexture(GL.GL_TEXTURE0)
        use_shadow = self.shadow is not None
        # near and small first, the ground last: the depth test then spares the
        # ground's shading wherever something stands on it
        self._lighting(self.inst, vp, light_vp, eye, use_shadow)
        for k in scene.MESHES:
            self.batch.draw(("solid", k))
        if shadow_table is None:
            self._lighting(self.static, vp, light_vp, eye, use_shadow)
            self.obstacle_mesh.draw()
        else:  # the shadow lookup only on the obstacles another caster's shadow can reach
            o_first, o_count = self._obstacle_ranges
            for prog, keep in ((self.static, self._obstacles_shaded), (self.static_lit, ~self._obstacles_shaded)):
                if keep.any():
                    self._lighting(prog, vp, light_vp, eye, use_shadow)
                    self.obstacle_mesh.draw_ranges(geo.merge_ranges(o_first, o_count, keep))
        first, count, centre, half, chunk = self._tiles
        b_first, b_count, b_centre, b_half, b_chunk, has_coarse = self._coarse
        c_lo, c_hi = self._chunks
        visible = geo.boxes_visible(geo.frustum_planes(vp), c_lo, c_hi)
        # far chunks coarse: a block's size on screen from the nearest point of the chunk's box
        near = np.linalg.norm(np.clip(eye, c_lo, c_hi) - eye, axis=1)
        per_metre = height / (2.0 * np.tan(0.5 * float(camera.fovy)))
        far = has_coarse & (LOD_BLOCK * self._cell * per_metre < LOD_PIXELS * near)
        # the fine tiles of the near chunks, the coarse blocks of the far ones; the shadow
        # lookup only on those a caster's shadow can reach
        fine, rough = (visible & ~far)[chunk], (visible & far)[b_chunk]
        fine_shaded, rough_shaded = fine, rough
        if shadow_table is not None:  # the tiles of the visible chunks a shadow can reach
            reach = visible.copy()
            reach[visible] = geo.boxes_in_shadow(light_vp, shadow_table, c_lo[visible], c_hi[visible])
            fine_shaded, rough_shaded = np.zeros_like(fine), np.zeros_like(rough)
            for shaded, keep, (c, h, of) in ((fine_shaded, reach & ~far, (centre, half, chunk)),
                                             (rough_shaded, reach & far, (b_centre, b_half, b_chunk))):
                if keep.any():
                    k = np.flatnonzero(keep[of])
                    shaded[k] = geo.centred_boxes_in_shadow(light_vp, shadow_table, c.take(k, 0), h.take(k, 0))
        self.ground_chunks = (int(fine_shaded.sum() + rough_shaded.sum()),
                              int((fine & ~fine_shaded).sum() + (rough & ~rough_shaded).sum()), int((visible & far).sum()))
        for prog, f_keep, r_keep in ((self.ground, fine_shaded, rough_shaded),
                                     (self.ground_lit, fine & ~fine_shaded, rough & ~rough_shaded)):
            if f_keep.any() or r_keep.any():
                self._lighting(prog, vp, light_vp, eye, use_shadow)
                prog.set("u_grid", float(self.grid))
                self.terrain_mesh.draw_ranges(geo.merge_ranges(first, count, f_keep)
                                              + geo.merge_ranges(b_first, b_count, r_keep))
        GL.glDisable(GL.GL_CULL_FACE)  # thin gizmo tubes: both sides
        self._draw_footprints(vp, eye)
        self.inst.use()
        for k in scene.MESHES:
            self.batch.draw(("overlay", k))
        # sky where nothing was drawn
        GL.glDepthFunc(GL.GL_LEQUAL)
        GL.glDepthMask(GL.GL_FALSE)
        self.sky.use()
        self.sky.set("u_inv_vp", np.linalg.inv(vp))
        self.sky.set("u_eye", eye)
        self.sky.set("u_sun_dir", SUN_DIR)
        self.sky.set("u_horizon", HORIZON)
        self.sky.set("u_zenith", ZENITH)
        self.sky.set("u_below", BELOW)
        GL.glBindVertexArray(self.sky_vao)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDepthFunc(GL.GL_LESS)
        if self.hud is not None and (status or help or corner):
            self.hud.draw(width, height, status, help, corner)
        GL.glBindVertexArray(0)


def is_software(renderer_name: str) -> bool:
    """True for CPU rasterisers (Mesa llvmpipe/softpipe, SwiftShader)."""
    name = renderer_name.lower()
    return any(k in name for k in ("llvmpipe", "softpipe", "swrast", "swiftshader", "software"))


def frame_camera(camera, crowd, s: int = 0) -> None:
    """Aim ``camera`` at spider ``s`` at once (no easing), from behind it."""
    camera.focus = crowd.pos[s].copy()
    camera.behind(float(crowd.yaw[s]))


def fit_distance(crowd, s: int = 0) -> float:
    """A camera distance that shows the spider with its legs and some ground around it."""
    r = slice(int(crowd.leg_start[s]), int(crowd.leg_start[s] + crowd.leg_count[s]))
    feet = crowd.handle[r]
    span = float(np.max(np.linalg.norm((feet - crowd.pos[s])[:, [0, 2]], axis=1), initial=1.0))
    return float(np.clip(2.6 * span + 1.5, 5.0, 30.0))


__all__ = ["Renderer", "frame_camera", "fit_distance"]
