"""Input: pygame events -> commands -> changes to the simulation, before the step.

Systems never read events.  :class:`Input` turns each frame's events into
small command objects (so a test can feed synthetic events and check what
comes out); :func:`apply` carries the commands out on a game
(:class:`game.play.Game` or anything with the same attributes): it sets
targets, rebuilds legs, asks the terrain stage for a new heightfield, moves
the camera and flips the game's flags.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import pygame

DRAG_PIXELS = 5  # a press that moves less than this is a click

# -- commands ---------------------------------------------------------------------


@dataclass(frozen=True)
class Quit:
    """Leave the game."""


@dataclass(frozen=True)
class TogglePause:
    """Pause or resume the simulation."""


@dataclass(frozen=True)
class ToggleGizmos:
    """Show or hide the debug gizmos."""


@dataclass(frozen=True)
class ChangeLegs:
    pairs: int  # +1 adds a pair (two legs), -1 removes one


@dataclass(frozen=True)
class NewTerrain:
    """Grow a new terrain seed (noise levels)."""


@dataclass(frozen=True)
class Screenshot:
    """Save the next frame as a PNG."""


@dataclass(frozen=True)
class NextSpider:
    """Follow and command the next spider."""


@dataclass(frozen=True)
class ToggleInspector:
    """Open or close the inspector panel (F1)."""


@dataclass(frozen=True)
class Save:
    """Write the tuned level to the ``--save`` file (Ctrl+S)."""


@dataclass(frozen=True)
class Click:
    x: float
    y: float
    crowd: bool = False  # Shift held: the whole crowd goes there, keeping its formation


@dataclass(frozen=True)
class Orbit:
    dx: float
    dy: float


@dataclass(frozen=True)
class Zoom:
    steps: float


@dataclass(frozen=True)
class Resize:
    width: int
    height: int


PLUS_KEYS = {pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS}
MINUS_KEYS = {pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_UNDERSCORE}

HELP = ("[click] walk there / pick a spider   [Shift+click] all go   [drag] orbit   [wheel] zoom   [+/-] legs   [R] new ground   "
        "[G] gizmos   [Space] pause   [Tab] next spider   [F1] inspector   [Ctrl+S] save level   "
        "[F12] screenshot   [Esc] quit")


class Input:
    """Turns pygame events into commands; tracks mouse drags (left or right button)."""

    def __init__(self) -> None:
        self._down: dict[int, tuple[int, int]] = {}
        self._dragged: set[int] = set()

    def translate(self, events) -> list:
        out = []
        for ev in events:
            out.extend(self.one(ev))
        return out

    def one(self, ev) -> list:
        t = ev.type
        if t == pygame.QUIT:
            return [Quit()]
        if t == pygame.KEYDOWN:
            return self._key(ev)
        if t == pygame.MOUSEBUTTONDOWN and ev.button in (1, 3):
            self._down[ev.button] = tuple(ev.pos)
            self._dragged.discard(ev.button)
            return []
        if t == pygame.MOUSEMOTION:
            held = [b for b in self._down]
            if not held:
                return []
            out = []
            for b in held:
                x0, y0 = self._down[b]
                if b not in self._dragged and (abs(ev.pos[0] - x0) + abs(ev.pos[1] - y0)) >= DRAG_PIXELS:
                    self._dragged.add(b)
                    out.append(Orbit(float(ev.pos[0] - x0), float(ev.pos[1] - y0)))
                elif b in self._dragged:
                    out.append(Orbit(float(ev.rel[0]), float(ev.rel[1])))
            return out[:1]
        if t == pygame.MOUSEBUTTONUP and ev.button in (1, 3):
            start = self._down.pop(ev.button, None)
            dragged = ev.button in self._dragged
            self._dragged.discard(ev.button)
            if ev.button == 1 and start is not None and not dragged:
                return [Click(float(ev.pos[0]), float(ev.pos[1]), crowd=_shift_held())]
            return []
        if t == pygame.MOUSEWHEEL:
            return [Zoom(float(ev.y))] if ev.y else []
        if t == pygame.VIDEORESIZE:
            return [Resize(int(ev.w), int(ev.h))]
        if t == getattr(pygame, "WINDOWSIZECHANGED", -1):
            return [Resize(int(ev.x), int(ev.y))]
        return []

    def _key(self, ev) -> list:
        key = ev.key
        text = getattr(ev, "unicode", "") or ""
        if key == pygame.K_ESCAPE:
            return [Quit()]
        if key == pygame.K_F1:
            return [ToggleInspector()]
        if key == pygame.K_s and getattr(ev, "mod", 0) & (pygame.KMOD_CTRL | pygame.KMOD_META):
            return [Save()]
        if key in PLUS_KEYS or text == "+":
            return [ChangeLegs(+1)]
        if key in MINUS_KEYS or text == "-":
            return [ChangeLegs(-1)]
        if key == pygame.K_SPACE:
            return [TogglePause()]
        if key == pygame.K_g:
            return [ToggleGizmos()]
        if key == pygame.K_r:
            return [NewTerrain()]
        if key == pygame.K_F12:
            return [Screenshot()]
        if key == pygame.K_TAB:
            return [NextSpider()]
        return []


def _shift_held() -> bool:
    """Whether Shift is down now (False where pygame's keyboard is not initialised)."""
    try:
        return bool(pygame.key.get_mods() & pygame.KMOD_SHIFT)
    except pygame.error:
        return False


def formation_targets(sim, xz):
    """(S, 2) targets that move the whole crowd to ``xz`` in its present formation.

    Each spider keeps its offset from the crowd's centre (so a swarm does not
    pile up on one point), clamped into the terrain square.
    """
    import numpy as np

    p = sim.crowd.pos[:, [0, 2]]
    half = 0.5 * float(sim.terrain.size) - 1.0
    return np.clip(np.asarray(xz, np.float64) + (p - p.mean(axis=0)), -half, half)


def apply(game, commands) -> None:
    """Carry out commands on ``game`` (its sim, camera and flags), before the next step."""
    for cmd in commands:
        _apply_one(game, cmd)


def _apply_one(game, cmd) -> None:
    sim = game.sim
    if isinstance(cmd, Quit):
        game.quit = True
    elif isinstance(cmd, TogglePause):
        game.paused = not game.paused
        game.accumulator = 0.0
    elif isinstance(cmd, ToggleGizmos):
        game.gizmos = not game.gizmos
    elif isinstance(cmd, ChangeLegs):
        s = game.selected
        from arakne.game.constants import MAX_PAIRS
        from arakne.game.rig import leg_pairs
        from arakne.game.spawn import leg_total

        before, legs_before = leg_pairs(sim.specs[s]), leg_total(sim.specs[s])
        sim.set_pairs(s, max(1, min(MAX_PAIRS, before + cmd.pairs)))
        legs = leg_total(sim.specs[s])
        if legs != legs_before:
            game.notify(f"a pair of legs {'added' if legs > legs_before else 'removed'}: {legs} legs")
        else:
            game.notify(f"already {legs} legs (the {'most' if cmd.pairs > 0 else 'fewest'} allowed)")
    elif isinstance(cmd, NewTerrain):
        terrain = sim.terrain
        if terrain.kind != "noise":
            game.notify("flat level: no ground to regenerate")
        else:
            terrain.seed = random.randrange(1, 1_000_000)
            terrain.dirty = True  # the terrain stage rebuilds it; the renderer follows its version
            game.notify(f"new ground: seed {terrain.seed}" + (" (when unpaused)" if game.paused else ""))
    elif isinstance(cmd, Screenshot):
        game.want_screenshot = True
    elif isinstance(cmd, NextSpider):
        game.selected = (game.selected + 1) % max(sim.crowd.n_spiders, 1)
        game.notify(f"spider {game.selected + 1} of {sim.crowd.n_spiders}")
    elif isinstance(cmd, ToggleInspector):
        game.toggle_inspector()
    elif isinstance(cmd, Save):
        game.save_level()
    elif isinstance(cmd, Click):
        picked = (game.pick_spider(cmd.x, cmd.y)
                  if hasattr(game, "pick_spider") and not cmd.crowd else None)
        if picked is not None and picked != game.selected:
            game.selected = picked
            game.notify(f"spider {picked + 1} of {sim.crowd.n_spiders}")
            return
        point = game.pick(cmd.x, cmd.y)
        if point is not None and cmd.crowd and sim.crowd.n_spiders > 1:
            targets = formation_targets(sim, (float(point[0]), float(point[2])))
            for s, xz in enumerate(targets):
                sim.set_target(s, _on_terrain(sim, xz[0], xz[1]))
            game.notify(f"all {len(targets)} spiders: target ({point[0]:.1f}, {point[2]:.1f})")
        elif point is not None:
            sim.set_target(game.selected, _on_terrain(sim, point[0], point[2]))
            game.notify(f"target ({point[0]:.1f}, {point[2]:.1f})")
    elif isinstance(cmd, Orbit):
        game.camera.orbit(cmd.dx, cmd.dy)
    elif isinstance(cmd, Zoom):
        game.camera.zoom(cmd.steps)
    elif isinstance(cmd, Resize):
        game.resize(cmd.width, cmd.height)


def _on_terrain(sim, x, z) -> tuple[float, float]:
    """A clicked point moved onto the terrain square (an obstacle's top may stand out past its edge)."""
    half = float(sim.terrain.size) / 2.0
    return min(max(float(x), -half), half), min(max(float(z), -half), half)
