"""The wheel as a user installs it: one import name, the README snippet beside the user's own modules.

The wheel is built from the checkout (``pip wheel``, the build backend from the
package index or pip's cache) and installed with ``pip install --no-deps`` into
a fresh venv made without pip.  The runtime dependencies are not downloaded
again: a ``.pth`` file in the new venv appends *this* venv's site-packages to
``sys.path``, after the new venv's own.  ``arakne`` itself therefore comes from
the wheel (checked), only the third-party libraries are shared; this venv's
editable hook is a ``.pth`` file too, and ``.pth`` files in an appended folder
are not run, so the checkout never leaks in.

Set ``ARAKNE_SLOW_TESTS=1`` to also run the whole ``arakne bench --quick`` from
the installed wheel (minutes).
"""

from __future__ import annotations

import json
import ast
import importlib.metadata
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
from pathlib import Path

import pytest

from helpers import ENV, ROOT

PACKAGES = ("components", "systems", "game", "levels", "mods", "benchmarks")


def _run(argv, **kw):
    kw.setdefault("timeout", 600)
    return subprocess.run(argv, capture_output=True, text=True, check=False, **kw)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv folder, its site-packages, the files pip put there) for a fresh wheel install."""
    tmp = tmp_path_factory.mktemp("wheel")
    dist = tmp / "dist"
    source = tmp / "source"  # a copy: setuptools builds in the source tree (build/, *.egg-info)
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", "tests", "*.nbi", "*.nbc"))
    build = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)],
                 env=dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1"))
    if build.returncode != 0:
        if re.search(r"connection|resolve|network|No matching distribution", build.stderr, re.I):
            pytest.skip(f"cannot fetch the build backend: {build.stderr.strip().splitlines()[-1]}")
        pytest.fail(f"pip wheel failed:\n{build.stderr}")
    (wheel,) = dist.glob("arakne-*.whl")

    venv = tmp / "venv"
    made = _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    assert made.returncode == 0, made.stderr
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .stdout.strip())
    before_bin = set(os.listdir(venv / "bin"))
    (site / "_arakne_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    inst = _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
                 "--no-index", "-q", str(wheel)], env=dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1"))
    assert inst.returncode == 0, inst.stderr
    landed = set(os.listdir(site)) - {"_arakne_test_deps.pth"}
    new_bin = set(os.listdir(venv / "bin")) - before_bin
    return venv, site, landed, new_bin


@pytest.fixture
def user_folder(tmp_path):
    """A user's game folder with its own ``game/`` package, ``components.py`` and more."""
    (tmp_path / "game").mkdir()
    (tmp_path / "game" / "__init__.py").write_text("OWNER = 'user'\n")
    (tmp_path / "components.py").write_text('"""The user\'s own components."""\nPosition = tuple\n')
    (tmp_path / "systems.py").write_text("OWNER = 'user'\n")
    (tmp_path / "levels").mkdir()
    (tmp_path / "mods.py").write_text("OWNER = 'user'\n")
    return tmp_path


def user_env():
    env = {k: v for k, v in ENV.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["ARAKNE_NO_ENTRY_POINT_MODS"] = "1"
    return env


@pytest.mark.slow
def test_only_arakne_lands_in_site_packages(installed):
    venv, site, landed, new_bin = installed
    dist_info = [n for n in landed if n.endswith(".dist-info")]
    assert dist_info and all(re.fullmatch(r"arakne-[0-9][^/]*\.dist-info", n) for n in dist_info)
    assert landed - set(dist_info) == {"arakne"}, sorted(landed)
    assert new_bin == {"arakne"}
    for name in PACKAGES:
        assert (site / "arakne" / name / "__init__.py").is_file(), name
    assert list((site / "arakne" / "levels").glob("*.json"))


def _doc_runs() -> list[tuple[str, str]]:
    """(label, script): the README's snippets read top to bottom as one script, each embedding.md one alone."""
    blocks = lambda text: re.findall(r"```python\n(.*?)```", text, re.S)  # noqa: E731
    readme = blocks((ROOT / "README.md").read_text())
    assert readme, "README.md has no python snippet"
    runs = [("README.md", "\n".join(readme))]
    guide = ROOT / "docs" / "embedding.md"
    if guide.exists():
        runs += [(f"docs/embedding.md #{i}", code) for i, code in enumerate(blocks(guide.read_text()))]
    return runs


@pytest.mark.slow
def test_doc_snippets_run_beside_the_users_own_modules(installed, user_folder):
    venv, site, _, _ = installed
    for i, (label, code) in enumerate(_doc_runs()):
        script = user_folder / f"snippet_{i}.py"
        code = code.replace("range(600)", "range(60)").replace("FRAMES = 600", "FRAMES = 60")
        script.write_text(textwrap.dedent(code) + textwrap.dedent(f"""
            import sys
            import arakne, components, game
            assert components.__file__.startswith({str(user_folder)!r}), components.__file__
            assert game.OWNER == "user"
            assert arakne.__file__.startswith({str(site)!r}), arakne.__file__
            print("snippet ok")
            """))
        r = _run([str(venv / "bin" / "python"), script.name], cwd=user_folder, env=user_env())
        assert r.returncode == 0 and "snippet ok" in r.stdout, f"{label}:\n{r.stdout}\n{r.stderr}"


@pytest.mark.slow
def test_the_minimal_mod_of_the_guide_runs_from_the_users_folder(installed, user_folder):
    venv, _, _, _ = installed
    guide = (ROOT / "docs" / "writing-a-mod.md").read_text()
    minimal = guide.split("## A minimal mod", 1)[1]
    code = re.search(r"```python\n(.*?)```", minimal, re.S).group(1)
    (user_folder / "count_steps.py").write_text(code)
    r = _run([str(venv / "bin" / "arakne"), "sim", "playground", "--frames", "130", "--mod", "count_steps.py"],
             cwd=user_folder, env=user_env())
    assert r.returncode == 0, r.stderr
    assert re.search(r"^\d+ feet in the air$", r.stdout, re.M), r.stdout


@pytest.mark.slow
def test_console_script_runs_from_the_wheel(installed, user_folder):
    venv, site, _, _ = installed
    r = _run([str(venv / "bin" / "arakne"), "sim", "playground", "--frames", "3", "--json"],
             cwd=user_folder, env=user_env())
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] == 3
    r = _run([str(venv / "bin" / "arakne"), "validate", "playground", "procedural", "colony"],
             cwd=user_folder, env=user_env())
    assert r.returncode == 0, r.stderr


def _third_party_imports(folder: Path) -> set[str]:
    names = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("arakne", "__future__")}


def _canonical(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def test_bench_extra_holds_what_the_benchmarks_import():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = {_canonical(r) for r in project["dependencies"] + project["optional-dependencies"]["bench"]}
    owners = importlib.metadata.packages_distributions()
    for module in _third_party_imports(ROOT / "benchmarks"):
        dists = {d.lower().replace("_", "-") for d in owners.get(module, [])}
        assert dists & declared, f"benchmarks import {module} ({dists or 'not installed'}): not in the bench extra"


@pytest.mark.slow
def test_bench_from_the_wheel(installed, user_folder):
    venv, site, _, _ = installed
    python = str(venv / "bin" / "python")
    imports = "; ".join(f"import arakne.benchmarks.{m}" for m in
                        ("run", "fabrik_bench", "frame_bench", "ground_bench", "startup_bench", "render_bench"))
    r = _run([python, "-c", imports + "; import ikpy, pyfabrik; print('ok')"], cwd=user_folder, env=user_env())
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr
    r = _run([str(venv / "bin" / "arakne"), "bench", "--help"], cwd=user_folder, env=user_env())
    assert r.returncode == 0 and "--quick" in r.stdout
    if os.environ.get("ARAKNE_SLOW_TESTS") != "1":
        return
    r = _run([str(venv / "bin" / "arakne"), "bench", "--quick"], cwd=user_folder, env=user_env(), timeout=3600)
    assert r.returncode == 0, r.stderr
    assert "Goals" in r.stdout


DONE_MEANS = r'''
import json, sys
import numpy as np
from PIL import Image
import esper
import arakne

x = np.linspace(-15, 15, 48)
grid = 0.25 * np.sin(x[None, :] / 3) * np.cos(x[:, None] / 4) + 0.25
np.save("ground.npy", grid)
Image.fromarray((grid / 0.5 * 65535).round().astype(np.uint16)).save("ground.png")
for name in ("ground.npy", "ground.png"):
    terrain = {"kind": "heightmap", "size": 30, "heights": name}
    if name.endswith(".png"):
        terrain["height_scale"] = 0.5
    with open("lvl.json", "w") as f:
        json.dump({"format": 1, "terrain": terrain, "spiders": []}, f)
    level = arakne.load_level("lvl.json")
    assert np.abs(level.terrain.grid - grid).max() < 1e-4
    esper.switch_world("mine")
    falls = []
    def on_footfall(sim, sid, leg, position):
        falls.append((sid, leg, np.array(position)))
    esper.set_handler("arakne_footfall", on_footfall)
    sim = arakne.Simulation(level, context="mine")
    monster = esper.create_entity("my own component")
    ids = [sim.spawn({"position": [-4, -4], "target": [-4, 2]}, entity=monster),
           sim.spawn({"position": [0, -4], "target": [0, 2]}),
           sim.spawn({"position": [4, -4], "target": [4, 2]})]
    assert ids == [0, 1, 2] and sim.ids == ids
    for frame in range(200):
        if frame == 50:
            sim.despawn(0)
            assert sim.spawn({"position": [0, 6], "target": [0, 1]}) == 3
        sim.step()
        c = sim.crowd
        planted = ~c.stepping
        feet = c.handle[planted]
        xs = np.interp(feet[:, 0], [-15, 15], [0, 47]); zs = np.interp(feet[:, 2], [-15, 15], [0, 47])
        i, j = np.floor(zs).astype(int).clip(0, 46), np.floor(xs).astype(int).clip(0, 46)
        lo = np.minimum.reduce([grid[i, j], grid[i + 1, j], grid[i, j + 1], grid[i + 1, j + 1]])
        hi = np.maximum.reduce([grid[i, j], grid[i + 1, j], grid[i, j + 1], grid[i + 1, j + 1]])
        assert np.all(feet[:, 1] >= lo - 0.03) and np.all(feet[:, 1] <= hi + 0.03)
    assert sim.ids == [1, 2, 3] and falls
    assert esper.entity_exists(monster) and esper.component_for_entity(monster, str) == "my own component"
    assert not esper.has_component(monster, arakne.Body)
    sim.close()
    esper.switch_world("default")
    esper.delete_world("mine")
print("done means ok")
'''


@pytest.mark.slow
def test_the_issue_script_runs_from_the_wheel_with_top_level_names_only(installed, user_folder):
    """Issue 24's "done means" script (heightmap from .npy and .png, spawns, a despawn mid-walk) from the wheel."""
    venv, _, _, _ = installed
    (user_folder / "done_means.py").write_text(DONE_MEANS)
    r = _run([str(venv / "bin" / "python"), "done_means.py"], cwd=user_folder, env=user_env())
    assert r.returncode == 0 and "done means ok" in r.stdout, f"{r.stdout}\n{r.stderr}"
