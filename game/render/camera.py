"""Camera math: projection, view, the follow/orbit camera, project and unproject.

Pure numpy (no OpenGL), so picking and framing are testable without a GL
context.  Matrices are 4x4 float64 acting on column vectors (``M @ p``);
the renderer uploads them with ``transpose=True``.  Screen pixels have x to
the right and y down, (0, 0) at the top-left corner, like pygame's mouse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["perspective", "orthographic", "look_at", "OrbitCamera", "project", "unproject_ray",
           "screen_to_ndc"]


def perspective(fovy: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective matrix (``fovy`` in radians, depth mapped to [-1, 1])."""
    f = 1.0 / math.tan(0.5 * fovy)
    m = np.zeros((4, 4))
    m[0, 0] = f / max(aspect, 1e-9)
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(left, right, bottom, top, near, far) -> np.ndarray:
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def look_at(eye, center, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    eye = np.asarray(eye, dtype=np.float64)
    f = np.asarray(center, dtype=np.float64) - eye
    f /= max(np.linalg.norm(f), 1e-12)
    up = np.asarray(up, dtype=np.float64)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight up/down: any side vector
        s = np.cross(f, [0.0, 0.0, 1.0])
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def screen_to_ndc(px, py, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (pixel centres at +0.5) to normalised device x, y."""
    x = 2.0 * (np.asarray(px, dtype=np.float64)) / width - 1.0
    y = 1.0 - 2.0 * (np.asarray(py, dtype=np.float64)) / height
    return x, y


def project(view_proj: np.ndarray, points, width: int, height: int):
    """World points (n,3) to pixels: returns ``(xy (n,2) pixels, depth (n,) in [-1,1], in_front (n,))``."""
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    h = np.c_[p, np.ones(len(p))] @ view_proj.T
    w = h[:, 3]
    front = w > 1e-9
    ndc = h[:, :3] / np.where(front, w, 1.0)[:, None]
    xy = np.empty((len(p), 2))
    xy[:, 0] = (ndc[:, 0] + 1.0) * 0.5 * width
    xy[:, 1] = (1.0 - ndc[:, 1]) * 0.5 * height
    return xy, ndc[:, 2], front


def unproject_ray(view_proj: np.ndarray, px: float, py: float, width: int, height: int):
    """The world ray through a pixel: ``(origin on the near plane (3,), unit direction (3,))``."""
    inv = np.linalg.inv(view_proj)
    x, y = screen_to_ndc(px, py, width, height)
    near = inv @ np.array([float(x), float(y), -1.0, 1.0])
    far = inv @ np.array([float(x), float(y), 1.0, 1.0])
    near = near[:3] / near[3]
    far = far[:3] / far[3]
    d = far - near
    return near, d / np.linalg.norm(d)


@dataclass
class OrbitCamera:
    """A camera orbiting a focus point that smoothly follows a spider.

    ``yaw`` turns the camera about +y (yaw 0 puts the eye on the +z side of
    the focus, looking toward -z), ``pitch`` is the elevation above the
    horizon, ``distance`` the eye's distance from the focus.
    """

    focus: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = math.pi
    pitch: float = math.radians(32.0)
    distance: float = 9.0
    fovy: float = math.radians(50.0)
    near: float = 0.1
    far: float = 400.0
    follow_rate: float = 4.0  # 1/s: exponential smoothing of the focus
    min_distance: float = 2.0
    max_distance: float = 60.0
    min_pitch: float = math.radians(5.0)
    max_pitch: float = math.radians(85.0)

    def behind(self, heading: float) -> None:
        """Put the eye behind a body facing ``heading`` (radians, yaw 0 faces +z)."""
        self.yaw = heading + math.pi

    def eye(self) -> np.ndarray:
        cp = math.cos(self.pitch)
        offset = np.array([cp * math.sin(self.yaw), math.sin(self.pitch), cp * math.cos(self.yaw)])
        return self.focus + self.distance * offset

    def view(self) -> np.ndarray:
        return look_at(self.eye(), self.focus)

    def projection(self, aspect: float) -> np.ndarray:
        return perspective(self.fovy, aspect, self.near, self.far)

    def view_proj(self, width: int, height: int) -> np.ndarray:
        return self.projection(width / max(height, 1)) @ self.view()

    # -- control -------------------------------------------------------------
    def follow(self, point, dt: float) -> None:
        """Ease the focus toward ``point`` (frame-rate independent)."""
        a = 1.0 - math.exp(-self.follow_rate * max(dt, 0.0))
        self.focus = self.focus + (np.asarray(point, dtype=np.float64) - self.focus) * a

    def face(self, up, dt: float) -> None:
        """Ease the eye round to the side a body's ``up`` points to (a spider on a wall stays in view).

        Only where ``up`` leans well off +y (a wall, an underside); on the
        ground the user's orbit is left alone.
        """
        up = np.asarray(up, dtype=np.float64)
        if math.hypot(up[0], up[2]) < 0.5:
            return
        want = math.atan2(up[0], up[2])
        err = (want - self.yaw + math.pi) % (2.0 * math.pi) - math.pi
        self.yaw += err * (1.0 - math.exp(-self.follow_rate * 0.5 * max(dt, 0.0)))

    def orbit(self, dx_pixels: float, dy_pixels: float, speed: float = 0.006) -> None:
        self.yaw -= dx_pixels * speed
        self.pitch = min(self.max_pitch, max(self.min_pitch, self.pitch + dy_pixels * speed))

    def zoom(self, steps: float) -> None:
        """Wheel steps: positive zooms in."""
        self.distance = min(self.max_distance, max(self.min_distance, self.distance * 0.88 ** steps))
