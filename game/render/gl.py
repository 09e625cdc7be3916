"""Thin OpenGL 3.3 core wrappers: programs, meshes (VAO/VBO), instancing, framebuffers."""

from __future__ import annotations

import ctypes

import numpy as np
from OpenGL import GL

from arakne.game.render.geometry import INSTANCE_FLOATS

F32 = 4


class GLError(RuntimeError):
    """An OpenGL call or shader build failed."""


def _compile(kind, source: str) -> int:
    shader = GL.glCreateShader(kind)
    GL.glShaderSource(shader, source)
    GL.glCompileShader(shader)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        log = GL.glGetShaderInfoLog(shader)
        log = log.decode(errors="replace") if isinstance(log, bytes) else str(log)
        raise GLError(f"shader does not compile: {log.strip()}")
    return shader


class Program:
    """A linked shader program with cached uniform locations."""

    def __init__(self, vs: str, fs: str):
        v = _compile(GL.GL_VERTEX_SHADER, vs)
        f = _compile(GL.GL_FRAGMENT_SHADER, fs)
        self.id = GL.glCreateProgram()
        GL.glAttachShader(self.id, v)
        GL.glAttachShader(self.id, f)
        GL.glLinkProgram(self.id)
        GL.glDeleteShader(v)
        GL.glDeleteShader(f)
        if not GL.glGetProgramiv(self.id, GL.GL_LINK_STATUS):
            log = GL.glGetProgramInfoLog(self.id)
            log = log.decode(errors="replace") if isinstance(log, bytes) else str(log)
            raise GLError(f"shader program does not link: {log.strip()}")
        self._loc: dict[str, int] = {}

    def use(self) -> "Program":
        GL.glUseProgram(self.id)
        return self

    def loc(self, name: str) -> int:
        loc = self._loc.get(name)
        if loc is None:
            loc = self._loc[name] = GL.glGetUniformLocation(self.id, name)
        return loc

    def set(self, name: str, value) -> None:
        """Set a uniform from a Python/numpy value (float, int, vec2..4, mat4)."""
        loc = self.loc(name)
        if loc < 0:
            return
        if isinstance(value, (bool, int, np.integer)):
            GL.glUniform1i(loc, int(value))
            return
        if isinstance(value, (float, np.floating)):
            GL.glUniform1f(loc, float(value))
            return
        a = np.asarray(value, dtype=np.float32)
        if a.shape == (4, 4):
            GL.glUniformMatrix4fv(loc, 1, GL.GL_TRUE, a)
        elif a.shape == (2,):
            GL.glUniform2f(loc, *a)
        elif a.shape == (3,):
            GL.glUniform3f(loc, *a)
        elif a.shape == (4,):
            GL.glUniform4f(loc, *a)
        else:
            raise ValueError(f"uniform {name}: unsupported shape {a.shape}")

    def delete(self) -> None:
        GL.glDeleteProgram(self.id)


def _attrib(index: int, size: int, stride: int, offset: int, divisor: int = 0) -> None:
    GL.glEnableVertexAttribArray(index)
    GL.glVertexAttribPointer(index, size, GL.GL_FLOAT, GL.GL_FALSE, stride, ctypes.c_void_p(offset))
    if divisor:
        GL.glVertexAttribDivisor(index, divisor)


class Mesh:
    """An indexed triangle mesh in one interleaved VBO: position, normal[, colour RGBA]."""

    def __init__(self, vertices, normals, indices, colours=None, dynamic: bool = False):
        self.vao = GL.glGenVertexArrays(1)
        self.vbo = GL.glGenBuffers(1)
        self.ebo = GL.glGenBuffers(1)
        self.has_colour = colours is not None
        self.count = 0
        self.usage = GL.GL_DYNAMIC_DRAW if dynamic else GL.GL_STATIC_DRAW
        GL.glBindVertexArray(self.vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.ebo)
        stride = (10 if self.has_colour else 6) * F32
        _attrib(0, 3, stride, 0)
        _attrib(1, 3, stride, 3 * F32)
        if self.has_colour:
            _attrib(2, 4, stride, 6 * F32)
        GL.glBindVertexArray(0)
        self.upload(vertices, normals, indices, colours)

    def upload(self, vertices, normals, indices, colours=None) -> None:
        parts = [np.asarray(vertices, np.float32).reshape(-1, 3), np.asarray(normals, np.float32).reshape(-1, 3)]
        if self.has_colour:
            parts.append(np.asarray(colours, np.float32).reshape(-1, 4))
        data = np.ascontiguousarray(np.concatenate(parts, axis=1), dtype=np.float32)
        idx = np.ascontiguousarray(np.asarray(indices, np.uint32).ravel())
        GL.glBindVertexArray(self.vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, max(data.nbytes, 4), data if data.size else None, self.usage)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.ebo)
        GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, max(idx.nbytes, 4), idx if idx.size else None, self.usage)
        GL.glBindVertexArray(0)
        self.count = int(idx.size)

    def draw(self) -> None:
        if self.count:
            GL.glBindVertexArray(self.vao)
            GL.glDrawElements(GL.GL_TRIANGLES, self.count, GL.GL_UNSIGNED_INT, None)

    def draw_ranges(self, ranges) -> None:
        """Draw only some index ranges: ``(first index, count)`` pairs (one multi-draw call)."""
        ranges = [(int(f), int(c)) for f, c in ranges if c]
        if not ranges:
            return
        GL.glBindVertexArray(self.vao)
        if len(ranges) == 1:
            GL.glDrawElements(GL.GL_TRIANGLES, ranges[0][1], GL.GL_UNSIGNED_INT, ctypes.c_void_p(ranges[0][0] * 4))
            return
        counts = np.array([c for _, c in ranges], np.int32)
        offsets = np.array([f * 4 for f, _ in ranges], np.uintp)
        GL.glMultiDrawElements(GL.GL_TRIANGLES, counts, GL.GL_UNSIGNED_INT,
                               offsets.ctypes.data_as(ctypes.POINTER(ctypes.c_void_p)), len(ranges))

    def delete(self) -> None:
        GL.glDeleteVertexArrays(1, [self.vao])
        GL.glDeleteBuffers(2, [self.vbo, self.ebo])


class InstancedMesh:
    """A unit mesh drawn once per instance row (mat4 + RGBA, see ``geometry``).

    The instance VBO is re-filled every frame (orphaned, then one sub-upload).
    """

    def __init__(self, vertices, normals, indices):
        self.vao = GL.glGenVertexArrays(1)
        self.vbo = GL.glGenBuffers(1)
        self.ebo = GL.glGenBuffers(1)
        self.ibo = GL.glGenBuffers(1)
        data = np.ascontiguousarray(np.concatenate([np.asarray(vertices, np.float32),
                                                    np.asarray(normals, np.float32)], axis=1))
        idx = np.ascontiguousarray(np.asarray(indices, np.uint32).ravel())
        self.count = int(idx.size)
        self.capacity = 0
        self.instances = 0
        GL.glBindVertexArray(self.vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, data.nbytes, data, GL.GL_STATIC_DRAW)
        _attrib(0, 3, 6 * F32, 0)
        _attrib(1, 3, 6 * F32, 3 * F32)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.ebo)
        GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, idx.nbytes, idx, GL.GL_STATIC_DRAW)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.ibo)
        stride = INSTANCE_FLOATS * F32
        for k in range(5):
            _attrib(3 + k, 4, stride, 4 * k * F32, divisor=1)
        GL.glBindVertexArray(0)

    def set_instances(self, rows: np.ndarray) -> None:
        rows = np.ascontiguousarray(rows, dtype=np.float32)
        self.instances = len(rows)
        if not self.instances:
            return
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.ibo)
        if rows.nbytes > self.capacity:
            self.capacity = max(rows.nbytes, 2 * self.capacity, 64 * INSTANCE_FLOATS * F32)
            GL.glBufferData(GL.GL_ARRAY_BUFFER, self.capacity, None, GL.GL_STREAM_DRAW)
        else:
            GL.glBufferData(GL.GL_ARRAY_BUFFER, self.capacity, None, GL.GL_STREAM_DRAW)  # orphan
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, rows.nbytes, rows)

    def draw(self) -> None:
        if self.instances:
            GL.glBindVertexArray(self.vao)
            GL.glDrawElementsInstanced(GL.GL_TRIANGLES, self.count, GL.GL_UNSIGNED_INT, None, self.instances)

    def delete(self) -> None:
        GL.glDeleteVertexArrays(1, [self.vao])
        GL.glDeleteBuffers(3, [self.vbo, self.ebo, self.ibo])


class InstanceBatch:
    """Unit meshes whose instances all live in one buffer, filled by one upload a frame.

    :meth:`upload` takes ``{key: [row blocks]}`` (a key is any hashable, the
    mesh name its last item), writes every row of the frame into the shared
    instance buffer at once and remembers each key's range; :meth:`draw`
    then issues one instanced draw for a key, pointing the mesh's instance
    attributes at its range (GL 3.3: no base-instance needed).
    """

    def __init__(self, meshes: dict):
        self.ibo = GL.glGenBuffers(1)
        self.capacity = 0
        self.ranges: dict = {}
        self.rows = 0
        self.uploads = 0  # buffer uploads so far (one a frame)
        self.draws = 0    # draw calls in the last frame
        self.meshes = {}
        for name, (vertices, normals, indices) in meshes.items():
            vao = GL.glGenVertexArrays(1)
            vbo, ebo = GL.glGenBuffers(2)
            data = np.ascontiguousarray(np.concatenate([np.asarray(vertices, np.float32),
                                                        np.asarray(normals, np.float32)], axis=1))
            idx = np.ascontiguousarray(np.asarray(indices, np.uint32).ravel())
            GL.glBindVertexArray(vao)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
            GL.glBufferData(GL.GL_ARRAY_BUFFER, data.nbytes, data, GL.GL_STATIC_DRAW)
            _attrib(0, 3, 6 * F32, 0)
            _attrib(1, 3, 6 * F32, 3 * F32)
            GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, ebo)
            GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, idx.nbytes, idx, GL.GL_STATIC_DRAW)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.ibo)
            for k in range(5):
                _attrib(3 + k, 4, INSTANCE_FLOATS * F32, 4 * k * F32, divisor=1)
            GL.glBindVertexArray(0)
            self.meshes[name] = (vao, vbo, ebo, int(idx.size))

    def upload(self, groups: dict) -> None:
        """All instance rows of the frame: ``{key: [(n, 20) float32 blocks]}``, one upload."""
        sizes = {k: sum(len(b) for b in blocks) for k, blocks in groups.items()}
        total = sum(sizes.values())
        self.ranges = {}
        self.rows = total
        self.draws = 0
        if not total:
            return
        data = np.empty((total, INSTANCE_FLOATS), np.float32)
        at = 0
        for k, blocks in groups.items():
            self.ranges[k] = (at, sizes[k])
            for b in blocks:
                data[at:at + len(b)] = b
                at += len(b)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.ibo)
        if data.nbytes > self.capacity:
            self.capacity = max(data.nbytes, 2 * self.capacity, 1024 * INSTANCE_FLOATS * F32)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, self.capacity, None, GL.GL_STREAM_DRAW)  # orphan
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, data.nbytes, data)
        self.uploads += 1

    def count(self, key) -> int:
        return self.ranges.get(key, (0, 0))[1]

    def draw(self, key, limit: int | None = None, mesh: str | None = None) -> None:
        """One instanced draw of ``key``'s rows (the first ``limit`` of them), with
        its own unit mesh or ``mesh`` (a coarser one of the same shape, for shadows)."""
        first, n = self.ranges.get(key, (0, 0))
        n = n if limit is None else min(n, limit)
        if not n:
            return
        vao, _, _, count = self.meshes[mesh or key[-1]]
        GL.glBindVertexArray(vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.ibo)
        stride = INSTANCE_FLOATS * F32
        for k in range(5):
            GL.glVertexAttribPointer(3 + k, 4, GL.GL_FLOAT, GL.GL_FALSE, stride,
                                     ctypes.c_void_p(first * stride + 4 * k * F32))
        GL.glDrawElementsInstanced(GL.GL_TRIANGLES, count, GL.GL_UNSIGNED_INT, None, n)
        self.draws += 1

    def delete(self) -> None:
        for vao, vbo, ebo, _ in self.meshes.values():
            GL.glDeleteVertexArrays(1, [vao])
            GL.glDeleteBuffers(2, [vbo, ebo])
        GL.glDeleteBuffers(1, [self.ibo])


class Texture2D:
    """An RGBA8 texture (HUD text)."""

    def __init__(self):
        self.id = GL.glGenTextures(1)
        self.size = (0, 0)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.id)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_EDGE)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_EDGE)

    def upload(self, rgba: bytes, width: int, height: int) -> None:
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.id)
        GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA8, width, height, 0, GL.GL_RGBA,
                        GL.GL_UNSIGNED_BYTE, rgba)
        self.size = (width, height)

    def delete(self) -> None:
        GL.glDeleteTextures([self.id])


class ShadowMap:
    """A depth texture with hardware comparison, rendered from the sun."""

    def __init__(self, size: int = 2048):
        self.size = size
        self.tex = GL.glGenTextures(1)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.tex)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_DEPTH_COMPONENT24, size, size, 0,
                        GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT, None)
        for p, v in ((GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR), (GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR),
                     (GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_BORDER), (GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_BORDER),
                     (GL.GL_TEXTURE_COMPARE_MODE, GL.GL_COMPARE_REF_TO_TEXTURE),
                     (GL.GL_TEXTURE_COMPARE_FUNC, GL.GL_LEQUAL)):
            GL.glTexParameteri(GL.GL_TEXTURE_2D, p, v)
        GL.glTexParameterfv(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_BORDER_COLOR, np.ones(4, np.float32))
        self.fbo = GL.glGenFramebuffers(1)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_TEXTURE_2D, self.tex, 0)
        GL.glDrawBuffer(GL.GL_NONE)
        GL.glReadBuffer(GL.GL_NONE)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise GLError(f"shadow framebuffer incomplete (status 0x{int(status):x})")

    def delete(self) -> None:
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteTextures([self.tex])


class RenderTarget:
    """An offscreen colour + depth framebuffer (optionally multisampled) with a read-back.

    Draw into ``fbo``; :meth:`read` resolves (when multisampled) and returns
    the picture as an (h, w, 3) uint8 array, top row first.
    """

    def __init__(self, width: int, height: int, samples: int = 4):
        self.width, self.height = int(width), int(height)
        self.samples = max(0, int(samples))
        self._rbs = []
        self.fbo = self._make(self.samples, depth=True)
        self.resolve = self._make(0, depth=False) if self.samples else self.fbo

    def _make(self, samples: int, depth: bool) -> int:
        fbo = GL.glGenFramebuffers(1)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        colour = GL.glGenRenderbuffers(1)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, colour)
        if samples:
            GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, samples, GL.GL_RGBA8, self.width, self.height)
        else:
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA8, self.width, self.height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, colour)
        self._rbs.append(colour)
        if depth:
            d = GL.glGenRenderbuffers(1)
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, d)
            if samples:
                GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, samples, GL.GL_DEPTH_COMPONENT24,
                                                    self.width, self.height)
            else:
                GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, self.width, self.height)
            GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, d)
            self._rbs.append(d)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise GLError(f"offscreen framebuffer incomplete (status 0x{int(status):x})")
        return fbo

    def blit_to(self, fbo: int = 0) -> None:
        """Resolve (or copy) the colour into framebuffer ``fbo`` of the same size."""
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, fbo)
        GL.glBlitFramebuffer(0, 0, self.width, self.height, 0, 0, self.width, self.height,
                             GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)

    def read(self) -> np.ndarray:
        if self.samples:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self.resolve)
            GL.glBlitFramebuffer(0, 0, self.width, self.height, 0, 0, self.width, self.height,
                                 GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.resolve)
        pixels = read_pixels(self.width, self.height)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        return pixels

    def delete(self) -> None:
        fbos = [self.fbo] + ([self.resolve] if self.resolve != self.fbo else [])
        GL.glDeleteFramebuffers(len(fbos), fbos)
        GL.glDeleteRenderbuffers(len(self._rbs), self._rbs)


def read_pixels(width: int, height: int) -> np.ndarray:
    """The bound read framebuffer as (h, w, 3) uint8, top row first."""
    GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
    raw = GL.glReadPixels(0, 0, width, height, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
    if not isinstance(raw, (bytes, bytearray)):
        raw = np.asarray(raw, dtype=np.uint8).tobytes()
    img = np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 3)
    return img[::-1].copy()
