"""Save (Ctrl+S) and hot reload round trips, headless: the Game with a stand-in renderer."""

from __future__ import annotations

import json
import os

import numpy as np
import pygame
import pytest
from arakne.game.cli import main
from arakne.game.inspector.files import LevelWatcher, default_save_path, save_level
from arakne.game.level import load_level, validate_all
from arakne.game.play import DT, Game, install_render_slot
from arakne.game.world import Simulation


class NoRenderer:
    samples = 0

    def draw(self, *a, **kw):
        pass


def ctrl_s():
    return pygame.event.Event(pygame.KEYDOWN, key=pygame.K_s, mod=pygame.KMOD_LCTRL, unicode="\x13", scancode=0)


@pytest.fixture
def level_file(tmp_path):
    path = tmp_path / "level.json"
    path.write_text(json.dumps({"format": 1, "name": "Edit me", "terrain": {"kind": "plane", "size": 30},
                                "spiders": [{"position": [0, 0], "target": [0, 10]},
                                            {"position": [4, 0], "target": [4, 10], "legs": {"pairs": 3}}]}))
    return path


@pytest.fixture
def game(level_file, tmp_path):
    sim = Simulation(load_level(str(level_file)))
    install_render_slot(sim)
    g = Game(sim, NoRenderer(), 640, 360, save_path=str(tmp_path / "tuned.json"), watch=str(level_file))
    yield g
    g.sim.close()


def test_default_save_path_is_the_level_name_in_the_working_folder(tmp_path):
    level = load_level("playground")
    assert default_save_path(level, str(tmp_path)) == str(tmp_path / "Playground-tuned.json")
    assert os.path.basename(default_save_path(level.model_copy(update={"name": "a/b c?"}))) == "a-b-c-tuned.json"


@pytest.mark.slow
def test_ctrl_s_writes_a_level_that_validates_and_replays(game, tmp_path):
    game.inspector.set("legs.step_height", 0.75, 1)
    game.inspector.set("legs.pairs", 5, 0)
    game.handle([ctrl_s()])
    saved = tmp_path / "tuned.json"
    assert game.last_save == str(saved) and saved.is_file()
    assert any(str(saved) in str(line) for line in game.status_lines())  # the HUD says where
    assert validate_all(str(saved)) == []
    data = json.loads(saved.read_text())
    assert data["format"] == 1 and data["name"] == "Edit me"
    assert data["spiders"][1]["legs"]["step_height"] == 0.75 and data["spiders"][0]["legs"]["pairs"] == 5
    assert data["spiders"][1]["position"] == [4, 0]  # the layout as loaded
    trace = tmp_path / "replay.jsonl"
    assert main(["sim", str(saved), "--frames", "90", "--trace", str(trace)]) == 0
    recs = [json.loads(line) for line in trace.read_text().splitlines()]
    assert len(recs[-1]["spiders"][0]["stepping"]) == 10
    lift = max(max(h[1] - t[1] for h, t, s in zip(sp["handles"], sp["targets"], sp["stepping"]) if s)
               for r in recs for sp in r["spiders"][1:] if any(sp["stepping"]))
    assert lift > 0.55  # the tuned step height is in the replay


def test_a_save_that_cannot_be_written_says_so_in_the_hud(game, tmp_path):
    game.save_path = str(tmp_path / "missing" / "x.json")
    assert game.save_level() is None
    assert any("not saved" in str(line) for line in game.status_lines())


def test_editing_the_level_file_reloads_it_in_place(game, level_file):
    for _ in range(60):
        game.advance(DT + 1e-9)
    pos = game.sim.crowd.pos.copy()
    frame = game.sim.frame
    data = json.loads(level_file.read_text())
    data["name"] = "Edited"
    data["spiders"][0]["legs"] = {"pairs": 2, "step_height": 0.5}
    level_file.write_text(json.dumps(data))
    assert game.poll_reload(force=True)
    sim = game.sim
    assert sim.level.name == "Edited" and int(sim.crowd.leg_count[0]) == 4
    assert sim.frame == frame
    np.testing.assert_allclose(sim.crowd.pos[:, [0, 2]], pos[:, [0, 2]])  # the spiders kept their place
    assert game.inspector.sim is sim and game.inspector.value("legs.step_height") == 0.5
    game.advance(DT + 1e-9)
    assert sim.frame == frame + 1


def test_a_reload_keeps_a_clicked_target_unless_the_edit_moves_the_targets(game, level_file):
    game.sim.set_target(0, (-6.0, 3.0))
    for _ in range(30):
        game.advance(DT + 1e-9)
    data = json.loads(level_file.read_text())
    data["spiders"][1]["legs"] = {"pairs": 3, "step_height": 0.6}  # not about targets
    level_file.write_text(json.dumps(data))
    assert game.poll_reload(force=True)
    np.testing.assert_allclose(game.sim.crowd.target, [[-6.0, 3.0], [4.0, 10.0]])
    before = game.sim.crowd.pos[0, [0, 2]].copy()
    for _ in range(30):
        game.advance(DT + 1e-9)
    assert np.hypot(*(game.sim.crowd.pos[0, [0, 2]] - [-6, 3])) < np.hypot(*(before - [-6, 3]))  # still going there
    data["spiders"][0]["target"] = [2, -8]  # the edit moves a target: the file wins
    level_file.write_text(json.dumps(data))
    assert game.poll_reload(force=True)
    np.testing.assert_allclose(game.sim.crowd.target, [[2.0, -8.0], [4.0, 10.0]])


def test_a_bad_edit_keeps_the_last_good_level_and_shows_the_error(game, level_file):
    before = game.sim
    level_file.write_text('{"format": 1, "terrain": {"kind": "plane"}, "spiders": [{"legs": {"pairs": 40}}]}')
    assert not game.poll_reload(force=True)
    assert game.sim is before
    err = game.reload_error
    assert "spiders[0].legs.pairs" in err and "kept the last good level" in err
    assert any("spiders[0].legs.pairs" in str(line) for line in game.status_lines())
    level_file.write_text("{ not json")
    assert not game.poll_reload(force=True) and "invalid JSON" in game.reload_error
    level_file.write_text(json.dumps({"format": 1, "terrain": {"kind": "plane", "size": 30}}))
    assert game.poll_reload(force=True) and game.reload_error is None
    assert game.sim.crowd.n_spiders == 1  # another layout: spawned as the file says


def test_the_watcher_sees_each_change_once(tmp_path):
    p = tmp_path / "l.json"
    p.write_text("a")
    w = LevelWatcher(str(p))
    assert not w.changed()
    p.write_text("bb")
    assert w.changed() and not w.changed()
    p.unlink()
    assert not w.changed()


def test_saving_over_the_watched_file_does_not_reload_it(game, level_file):
    game.save_path = str(level_file)
    game.inspector.set("legs.step_gap", 0.4)
    sim = game.sim
    assert game.save_level() == str(level_file)
    assert not game.poll_reload() and game.sim is sim
    assert load_level(str(level_file)).spiders[0].legs.step_gap == 0.4


def test_save_refuses_a_level_that_would_not_validate(tmp_path):
    from arakne.game.errors import UserError

    level = load_level("playground")
    bad = level.model_copy(update={"targets": [[999.0, 0.0]]})  # outside the terrain square
    with pytest.raises(UserError):
        save_level(bad, str(tmp_path / "bad.json"))
    assert not (tmp_path / "bad.json").exists()


def test_a_saved_copy_of_a_heightmap_level_finds_its_grid_from_another_folder(tmp_path):
    """A relative ``heights`` path is relative to the level file: a copy saved elsewhere is rebased."""
    (tmp_path / "levels").mkdir()
    (tmp_path / "out").mkdir()
    grid = np.linspace(0.0, 1.0, 64).reshape(8, 8)
    np.save(tmp_path / "levels" / "ground.npy", grid)
    source = tmp_path / "levels" / "hills.json"
    source.write_text(json.dumps({"format": 1, "terrain": {"kind": "heightmap", "size": 10, "heights": "ground.npy"}}))
    level = load_level(str(source))
    copy = save_level(level, str(tmp_path / "out" / "tuned.json"))
    assert json.loads(open(copy).read())["terrain"]["heights"] == os.path.join("..", "levels", "ground.npy")
    beside = save_level(level, str(tmp_path / "levels" / "tuned.json"))
    assert json.loads(open(beside).read())["terrain"]["heights"] == "ground.npy"
    again = Simulation(load_level(copy))
    try:
        again.step()
        assert np.allclose(again.terrain.heights, grid)
    finally:
        again.close()
