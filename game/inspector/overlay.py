"""Dear ImGui (imgui-bundle) over the OpenGL scene of the pygame window.

imgui-bundle's programmable-pipeline renderer draws the UI; this module adds
the small pygame input bridge (mouse, wheel, the keys a text field needs,
typed characters) and says which events ImGui keeps for itself, so a click
on the panel never sets a target and a drag on a slider never orbits.
Needs a current OpenGL 3.3 core context.
"""

from __future__ import annotations

import ctypes
import time

import OpenGL.GL as gl
import pygame
from imgui_bundle import imgui, implot
from imgui_bundle.python_backends.opengl_backend_programmable import (
    ProgrammablePipelineRenderer,
)

__all__ = ["Overlay"]

_KEYS = {
    pygame.K_LEFT: imgui.Key.left_arrow, pygame.K_RIGHT: imgui.Key.right_arrow,
    pygame.K_UP: imgui.Key.up_arrow, pygame.K_DOWN: imgui.Key.down_arrow,
    pygame.K_HOME: imgui.Key.home, pygame.K_END: imgui.Key.end,
    pygame.K_DELETE: imgui.Key.delete, pygame.K_BACKSPACE: imgui.Key.backspace,
    pygame.K_RETURN: imgui.Key.enter, pygame.K_KP_ENTER: imgui.Key.keypad_enter,
    pygame.K_ESCAPE: imgui.Key.escape, pygame.K_TAB: imgui.Key.tab,
    pygame.K_a: imgui.Key.a, pygame.K_c: imgui.Key.c, pygame.K_v: imgui.Key.v,
    pygame.K_x: imgui.Key.x, pygame.K_z: imgui.Key.z,
    pygame.K_LCTRL: imgui.Key.left_ctrl, pygame.K_RCTRL: imgui.Key.right_ctrl,
    pygame.K_LSHIFT: imgui.Key.left_shift, pygame.K_RSHIFT: imgui.Key.right_shift,
    pygame.K_LALT: imgui.Key.left_alt, pygame.K_RALT: imgui.Key.right_alt,
}
_MODS = {
    pygame.K_LCTRL: imgui.Key.mod_ctrl, pygame.K_RCTRL: imgui.Key.mod_ctrl,
    pygame.K_LSHIFT: imgui.Key.mod_shift, pygame.K_RSHIFT: imgui.Key.mod_shift,
    pygame.K_LALT: imgui.Key.mod_alt, pygame.K_RALT: imgui.Key.mod_alt,
}
_BUTTONS = {1: 0, 3: 1, 2: 2}


class _LeanRenderer(ProgrammablePipelineRenderer):
    """imgui-bundle's renderer without its GL state backup (15 ``glGet`` calls a frame).

    Each ``glGet`` waits for a software rasteriser to catch up (about 1 ms
    apiece on llvmpipe); the scene renderer sets what it needs every frame
    anyway, so this one only puts back the few switches it changes.
    """

    def render(self, draw_data) -> None:
        io = self.io
        display_width, display_height = io.display_size
        fb_width = int(display_width * io.display_framebuffer_scale[0])
        fb_height = int(display_height * io.display_framebuffer_scale[1])
        self._update_textures()
        if fb_width == 0 or fb_height == 0:
            return
        draw_data.scale_clip_rects(io.display_framebuffer_scale)
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendEquation(gl.GL_FUNC_ADD)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
        gl.glDisable(gl.GL_CULL_FACE)
        gl.glDisable(gl.GL_DEPTH_TEST)
        gl.glEnable(gl.GL_SCISSOR_TEST)
        gl.glActiveTexture(gl.GL_TEXTURE0)
        gl.glViewport(0, 0, fb_width, fb_height)
        ortho = (ctypes.c_float * 16)(2.0 / display_width, 0.0, 0.0, 0.0, 0.0, 2.0 / -display_height, 0.0, 0.0,
                                      0.0, 0.0, -1.0, 0.0, -1.0, 1.0, 0.0, 1.0)
        gl.glUseProgram(self._shader_handle)
        gl.glUniform1i(self._attrib_location_tex, 0)
        gl.glUniformMatrix4fv(self._attrib_proj_mtx, 1, gl.GL_FALSE, ortho)
        gl.glBindVertexArray(self._vao_handle)
        index_type = gl.GL_UNSIGNED_SHORT if imgui.INDEX_SIZE == 2 else gl.GL_UNSIGNED_INT
        for commands in draw_data.cmd_lists:
            gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._vbo_handle)
            gl.glBufferData(gl.GL_ARRAY_BUFFER, commands.vtx_buffer.size() * imgui.VERTEX_SIZE,
                            ctypes.c_void_p(commands.vtx_buffer.data_address()), gl.GL_STREAM_DRAW)
            gl.glBindBuffer(gl.GL_ELEMENT_ARRAY_BUFFER, self._elements_handle)
            gl.glBufferData(gl.GL_ELEMENT_ARRAY_BUFFER, commands.idx_buffer.size() * imgui.INDEX_SIZE,
                            ctypes.c_void_p(commands.idx_buffer.data_address()), gl.GL_STREAM_DRAW)
            for command in commands.cmd_buffer:
                gl.glBindTexture(gl.GL_TEXTURE_2D, command.tex_ref.get_tex_id())
                x, y, z, w = command.clip_rect
                gl.glScissor(int(x), int(fb_height - w), int(z - x), int(w - y))
                gl.glDrawElements(gl.GL_TRIANGLES, command.elem_count, index_type,
                                  ctypes.c_void_p(command.idx_offset * imgui.INDEX_SIZE))
        # what the scene renderer and the HUD expect to find
        gl.glDisable(gl.GL_SCISSOR_TEST)
        gl.glDisable(gl.GL_BLEND)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glBindVertexArray(0)
        gl.glUseProgram(0)


class Overlay:
    """One ImGui + ImPlot context and its GL renderer; ``frame(draw)`` draws one UI frame."""

    def __init__(self, scale: float = 1.0):
        self.context = imgui.create_context()
        self.plot_context = implot.create_context()
        io = imgui.get_io()
        io.set_ini_filename(None)  # nothing written to the working folder
        imgui.get_style().font_scale_main = scale
        imgui.style_colors_dark()
        style = imgui.get_style()
        style.window_rounding = 6.0
        style.frame_rounding = 3.0
        style.grab_rounding = 3.0
        self.renderer = _LeanRenderer()
        self._last = None

    # -- input ---------------------------------------------------------------------
    @property
    def wants_mouse(self) -> bool:
        return bool(imgui.get_io().want_capture_mouse)

    @property
    def wants_keyboard(self) -> bool:
        return bool(imgui.get_io().want_capture_keyboard)

    def feed(self, event) -> bool:
        """Give one pygame event to ImGui; True when ImGui keeps it (the game must not see it)."""
        io = imgui.get_io()
        t = event.type
        if t == pygame.MOUSEMOTION:
            io.add_mouse_pos_event(float(event.pos[0]), float(event.pos[1]))
            return False
        if t in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP):
            if event.button in _BUTTONS:
                io.add_mouse_pos_event(float(event.pos[0]), float(event.pos[1]))
                io.add_mouse_button_event(_BUTTONS[event.button], t == pygame.MOUSEBUTTONDOWN)
            # a press on the panel is ImGui's; a release always reaches the game too
            return t == pygame.MOUSEBUTTONDOWN and self.wants_mouse
        if t == pygame.MOUSEWHEEL:
            io.add_mouse_wheel_event(float(event.x), float(event.y))
            return self.wants_mouse
        if t in (pygame.KEYDOWN, pygame.KEYUP):
            down = t == pygame.KEYDOWN
            if event.key in _KEYS:
                io.add_key_event(_KEYS[event.key], down)
            if event.key in _MODS:
                io.add_key_event(_MODS[event.key], down)
            typing = self.wants_keyboard and io.want_text_input
            if down and typing:
                for ch in getattr(event, "unicode", "") or "":
                    if 32 <= ord(ch) < 0x10000 and ord(ch) != 127:
                        io.add_input_character(ord(ch))
            return typing and event.key not in (pygame.K_F1, pygame.K_ESCAPE)
        if t == getattr(pygame, "WINDOWLEAVE", -1):
            io.add_mouse_pos_event(-3.4e38, -3.4e38)
        return False

    # -- drawing -------------------------------------------------------------------
    def frame(self, width: int, height: int, draw) -> None:
        """One UI frame of ``width`` x ``height`` pixels into the bound framebuffer: ``draw()`` builds it."""
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(float(width), float(height))
        now = time.perf_counter()
        io.delta_time = max(now - self._last, 1e-4) if self._last is not None else 1.0 / 60.0
        self._last = now
        imgui.new_frame()
        try:
            draw()
        finally:
            imgui.render()
        self.renderer.render(imgui.get_draw_data())

    def close(self) -> None:
        try:
            self.renderer._invalidate_device_objects()
        except Exception:  # noqa: BLE001, S110 - the GL context may already be gone: nothing to free
            pass
        implot.destroy_context(self.plot_context)
        imgui.destroy_context(self.context)
