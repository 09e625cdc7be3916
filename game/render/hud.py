"""HUD text: lines rendered with pygame.font into textures, drawn as screen quads."""

from __future__ import annotations

import numpy as np
import pygame
from OpenGL import GL

from arakne.game.render import shaders
from arakne.game.render.gl import Program, Texture2D

WHITE = (235, 238, 242)
DIM = (170, 178, 190)
WARN = (255, 180, 70)
BAD = (255, 95, 80)
GOOD = (140, 230, 140)

Line = tuple  # (text, colour) or a list of (text, colour) segments


class Panel:
    """One block of text lines on a translucent rounded background."""

    def __init__(self, font: "pygame.font.Font", pad: int = 8):
        self.font = font
        self.pad = pad
        # textures used in turn: re-filling one that a frame still being rasterised
        # reads makes a (software) driver wait for that frame; with three, the one
        # re-filled was last drawn two frames ago
        self._texs = [Texture2D() for _ in range(3)]
        self.tex = self._texs[0]
        self.key = None
        self.size = (0, 0)

    def set(self, lines: list) -> None:
        key = tuple(tuple(l) if isinstance(l, list) else l for l in lines)
        if key == self.key:
            return
        self.key = key
        rows = []
        for line in lines:
            segs = line if isinstance(line, list) else [line]
            rendered = [self.font.render(text, True, colour) for text, colour in segs if text]
            rows.append(rendered)
        lh = self.font.get_linesize()
        w = max((sum(s.get_width() for s in r) for r in rows), default=0) + 2 * self.pad
        h = lh * len(rows) + 2 * self.pad
        if not rows:
            self.size = (0, 0)
            return
        surf = pygame.Surface((w, h), pygame.SRCALPHA)
        pygame.draw.rect(surf, (12, 16, 24, 165), surf.get_rect(), border_radius=7)
        y = self.pad
        for r in rows:
            x = self.pad
            for s in r:
                surf.blit(s, (x, y))
                x += s.get_width()
            y += lh
        self.tex = self._texs[(self._texs.index(self.tex) + 1) % len(self._texs)]
        self.tex.upload(pygame.image.tobytes(surf, "RGBA", False), w, h)
        self.size = (w, h)


class Hud:
    """Top-left status panel, bottom key-help panel, optional top-right caption."""

    def __init__(self, font_size: int = 18):
        if not pygame.font.get_init():
            pygame.font.init()
        self.font = pygame.font.Font(None, font_size + 4)
        self.small = pygame.font.Font(None, font_size)
        self.prog = Program(shaders.HUD_VS, shaders.HUD_FS)
        self.status = Panel(self.font)
        self.help = Panel(self.small)
        self.corner = Panel(self.small)
        self.vao = GL.glGenVertexArrays(1)
        self.vbo = GL.glGenBuffers(1)
        GL.glBindVertexArray(self.vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, 6 * 4 * 4, None, GL.GL_DYNAMIC_DRAW)
        import ctypes

        GL.glEnableVertexAttribArray(0)
        GL.glVertexAttribPointer(0, 2, GL.GL_FLOAT, GL.GL_FALSE, 16, ctypes.c_void_p(0))
        GL.glEnableVertexAttribArray(1)
        GL.glVertexAttribPointer(1, 2, GL.GL_FLOAT, GL.GL_FALSE, 16, ctypes.c_void_p(8))
        GL.glBindVertexArray(0)

    def _quad(self, panel: Panel, x: float, y: float) -> None:
        w, h = panel.size
        if not w:
            return
        q = np.array([[x, y, 0, 0], [x + w, y, 1, 0], [x + w, y + h, 1, 1],
                      [x, y, 0, 0], [x + w, y + h, 1, 1], [x, y + h, 0, 1]], np.float32)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, q.nbytes, q)
        GL.glBindTexture(GL.GL_TEXTURE_2D, panel.tex.id)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 6)

    def draw(self, width: int, height: int, status=(), help=(), corner=()) -> None:
        self.status.set(list(status))
        self.help.set(list(help))
        self.corner.set(list(corner))
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glDisable(GL.GL_CULL_FACE)
        GL.glEnable(GL.GL_BLEND)
        GL.glBlendFunc(GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA)
        self.prog.use()
        self.prog.set("u_screen", np.array([width, height], np.float32))
        self.prog.set("u_tex", 0)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        GL.glBindVertexArray(self.vao)
        margin = 10
        self._quad(self.status, margin, margin)
        self._quad(self.help, margin, height - margin - self.help.size[1])
        self._quad(self.corner, width - margin - self.corner.size[0], margin)
        GL.glBindVertexArray(0)
        GL.glDisable(GL.GL_BLEND)
        GL.glEnable(GL.GL_DEPTH_TEST)
