"""Camera math: projection, view, the follow/orbit camera, project and unproject.

Pure numpy (no OpenGL), so picking and framing are testable without a GL
context; :func:`follow_clear` casts one or three rays (``systems.raycast``)
so an obstacle between the camera and the spider never hides it.  Matrices are 4x4 float64 acting on column vectors (``M @ p``);
the renderer uploads them with ``transpose=True``.  Screen pixels have x to
the right and y down, (0, 0) at the top-left corner, like pygame's mouse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "OrbitCamera",
    "clear_distance",
    "follow_clear",
    "look_at",
    "orthographic",
    "perspective",
    "project",
    "screen_to_ndc",
    "unproject_ray",
]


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
    #: the distance and extra pitch actually used, so an obstacle never hides the focus
    #: (see :meth:`keep_clear`): ``distance`` and ``pitch`` stay what the user chose
    view_distance: float = math.inf
    lift: float = 0.0

    def behind(self, heading: float) -> None:
        """Put the eye behind a body facing ``heading`` (radians, yaw 0 faces +z)."""
        self.yaw = heading + math.pi

    def direction(self, lift: float | None = None) -> np.ndarray:
        """Unit vector from the focus toward the eye."""
        pitch = min(self.max_pitch, self.pitch + (self.lift if lift is None else lift))
        cp = math.cos(pitch)
        return np.array([cp * math.sin(self.yaw), math.sin(pitch), cp * math.cos(self.yaw)])

    def eye(self) -> np.ndarray:
        return self.focus + min(self.distance, self.view_distance) * self.direction()

    def keep_clear(self, free: float, lift: float, dt: float) -> None:
        """Pull in to ``free`` metres and raise by ``lift`` radians at once; ease back out when clear.

        ``free`` is how far the eye may be from the focus before something
        solid is in between (along the lifted direction).
        """
        a = 1.0 - math.exp(-2.5 * max(dt, 0.0))
        self.lift = lift if lift >= self.lift else self.lift + (lift - self.lift) * a
        want = min(self.distance, max(free, 0.3))
        current = min(self.view_distance, self.distance)
        self.view_distance = want if want <= current else current + (want - current) * a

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


def clear_distance(camera: OrbitCamera, terrain, obstacles, lift: float = 0.0, margin: float = 0.35) -> float:
    """How far from the focus the eye can be, toward the camera, before the ground or an obstacle is in between."""
    from arakne.systems.ground_service import ground

    d = camera.direction(lift)
    t, hit, _ = ground(terrain, obstacles).pick(camera.focus[None, :] + 0.05 * d, d[None, :],
                                                camera.distance + margin)
    return float(t[0] - margin) if bool(hit[0]) else math.inf


def follow_clear(camera: OrbitCamera, terrain, obstacles, dt: float) -> None:
    """Keep the focus visible: raise the camera or pull it closer when something is in the way."""
    free = clear_distance(camera, terrain, obstacles)
    lift = 0.0
    if free < 0.7 * camera.distance:
        for extra in (math.radians(20.0), math.radians(40.0)):
            higher = clear_distance(camera, terrain, obstacles, extra)
            if higher > free + 0.5:
                free, lift = higher, extra
                if higher >= camera.distance:
                    break
    camera.keep_clear(free, lift, dt)
