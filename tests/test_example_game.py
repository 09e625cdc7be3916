"""The example game in examples/ runs headless: clicks spawn spiders, a key despawns one, footfalls puff."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "spider_garden.py"


@pytest.mark.slow
def test_the_example_game_runs_headless_with_clicks_and_keys():
    script = (
        "import sys, pygame; sys.argv = ['x', '--headless', '--frames', '300'];"
        f"sys.path.insert(0, {str(EXAMPLE.parent)!r}); import spider_garden as g;"
        "orig = g.pygame.event.get; n = [0]\n"
        "def events():\n"
        "    n[0] += 1; out = list(orig())\n"
        "    if n[0] in (5, 10, 15): out.append(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=(150 + 20 * n[0], 300)))\n"
        "    if n[0] == 40: out.append(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=3, pos=(300, 100)))\n"
        "    if n[0] == 200: out.append(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE))\n"
        "    return out\n"
        "g.pygame.event.get = events\n"
        "raise SystemExit(g.main())\n"
    )
    env = {**os.environ, "SDL_VIDEODRIVER": "offscreen", "SDL_AUDIODRIVER": "dummy"}
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=600)
    assert run.returncode == 0, run.stderr
    words = run.stdout.split()
    got = dict(zip(words[::2], map(int, words[1::2])))
    assert got["frames"] == 300 and got["spiders"] == 2 and got["footfalls"] > 20


YARD = EXAMPLE.parent / "creature_yard.py"


@pytest.mark.slow
def test_the_creature_yard_walks_three_builds_over_changing_ground():
    """Spider, crab and ant on the game's heightmap, a sliding platform, a crater, a despawn, two arrivals."""
    run = subprocess.run([sys.executable, str(YARD), "--frames", "900"], capture_output=True, text=True,
                         timeout=600, env={**os.environ, "ARAKNE_JIT": os.environ.get("ARAKNE_JIT", "wait")})
    assert run.returncode == 0, run.stderr
    lines = [line.split() for line in run.stdout.splitlines()]
    got = {w[0]: int(w[1]) for w in lines if w[0] != "body"}
    assert got["frames"] == 900 and got["spiders"] == 2 and got["arrived"] == 2 and got["footfalls"] > 100
    bodies = {int(w[1]): [float(v) for v in w[2:]] for w in lines if w[0] == "body"}
    assert sorted(bodies) == [1, 2]  # the spider (id 0) left; the crab and the ant are where they were sent
    assert abs(bodies[1][0] - 3) < 0.4 and abs(bodies[1][2] - 3) < 0.4
    assert abs(bodies[2][0] + 3) < 0.4 and abs(bodies[2][2] + 2) < 0.4
