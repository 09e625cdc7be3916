"""Opening a pygame window with an OpenGL 3.3 core context.

Failures become a :class:`game.errors.UserError` (``cannot open an OpenGL
window: ...``), which the CLI prints as one line with exit status 2.
"""

from __future__ import annotations

import os
import sys

from arakne.game.errors import UserError

MIN_GL = (3, 3)


def use_offscreen_driver() -> None:
    """Render without a screen: SDL's offscreen video driver (EGL), unless one is chosen."""
    os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")


def _match_pyopengl_platform(driver: str | None = None) -> None:
    """Make PyOpenGL look contexts up the way SDL makes them (EGL or GLX).

    Must run before OpenGL is first imported; a ``PYOPENGL_PLATFORM`` set by
    the user wins.
    """
    if "OpenGL" in sys.modules:
        return
    driver = driver or os.environ.get("SDL_VIDEODRIVER", "")
    if driver in ("offscreen", "wayland", "kmsdrm"):
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    elif driver == "x11" and not os.environ.get("SDL_VIDEO_X11_FORCE_EGL"):
        os.environ.setdefault("PYOPENGL_PLATFORM", "glx")


def _pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


def gl_version() -> tuple[int, int]:
    from OpenGL import GL

    try:
        return int(GL.glGetIntegerv(GL.GL_MAJOR_VERSION)), int(GL.glGetIntegerv(GL.GL_MINOR_VERSION))
    except Exception:  # noqa: BLE001 - very old drivers
        text = GL.glGetString(GL.GL_VERSION).decode(errors="replace")
        major, minor = text.split()[0].split(".")[:2]
        return int(major), int(minor)


def open_window(size: tuple[int, int], title: str, *, hidden: bool = False,
                resizable: bool = True, samples: int = 4):
    """Create the window and make its GL context current; returns the pygame surface."""
    pygame = _pygame()
    try:
        pygame.display.init()
        pygame.font.init()
    except Exception as exc:  # noqa: BLE001 - pygame.error and friends
        raise UserError(None, None, f"cannot open an OpenGL window: {exc}") from None
    _match_pyopengl_platform(pygame.display.get_driver())

    flags = pygame.OPENGL | pygame.DOUBLEBUF
    if resizable:
        flags |= pygame.RESIZABLE
    if hidden:
        flags |= pygame.HIDDEN
    last = "unknown error"
    for msaa in ([samples, 0] if samples else [0]):
        pygame.display.gl_set_attribute(pygame.GL_CONTEXT_MAJOR_VERSION, MIN_GL[0])
        pygame.display.gl_set_attribute(pygame.GL_CONTEXT_MINOR_VERSION, MIN_GL[1])
        pygame.display.gl_set_attribute(pygame.GL_CONTEXT_PROFILE_MASK, pygame.GL_CONTEXT_PROFILE_CORE)
        pygame.display.gl_set_attribute(pygame.GL_DEPTH_SIZE, 24)
        pygame.display.gl_set_attribute(pygame.GL_MULTISAMPLEBUFFERS, 1 if msaa else 0)
        pygame.display.gl_set_attribute(pygame.GL_MULTISAMPLESAMPLES, msaa)
        try:
            surface = pygame.display.set_mode(tuple(size), flags)
        except Exception as exc:  # noqa: BLE001
            last = str(exc) or type(exc).__name__
            continue
        try:
            version = gl_version()
        except Exception as exc:  # noqa: BLE001
            last = f"no usable GL context ({type(exc).__name__}: {exc})"
            continue
        if version < MIN_GL:
            last = f"OpenGL {version[0]}.{version[1]} is too old (need {MIN_GL[0]}.{MIN_GL[1]} core)"
            continue
        pygame.display.set_caption(title)
        return surface
    pygame.display.quit()
    raise UserError(None, None, f"cannot open an OpenGL window: {last}")


def close_window() -> None:
    pygame = _pygame()
    pygame.display.quit()
