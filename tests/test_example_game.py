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
