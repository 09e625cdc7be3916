"""Dear ImGui (imgui-bundle) over the OpenGL scene of the pygame window.

imgui-bundle's programmable-pipeline renderer draws the UI; this module adds
the small pygame input bridge (mouse, wheel, the keys a text field needs,
typed characters) and says which events ImGui keeps for itself, so a click
on the panel never sets a target and a drag on a slider never orbits.
Needs a current OpenGL 3.3 core context.
"""

from __future__ import annotations

import time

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
        self.renderer = ProgrammablePipelineRenderer()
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
