"""``arakne plot``: gait diagrams, body height and tilt, speed from a trace, as a PNG."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from arakne.game.cli import main
from arakne.game.plot import read_trace, spider_series, stance_intervals

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    d = tmp_path_factory.mktemp("plot")
    out = {}
    for pairs in (3, 4):
        path = d / f"t{pairs}.jsonl"
        assert main(["sim", "playground", "--pairs", str(pairs), "--frames", "240", "--trace", str(path)]) == 0
        out[pairs] = path
    return out


@pytest.mark.slow
def test_plot_writes_a_png_per_trace(traces, tmp_path, capsys):
    from PIL import Image

    for pairs, trace in traces.items():
        png = tmp_path / f"gait{pairs}.png"
        assert main(["plot", str(trace), "--out", str(png)]) == 0
        assert "240 frames, 1 spider" in capsys.readouterr().out
        with Image.open(png) as im:
            assert im.format == "PNG" and im.size[0] >= 1000
            pixels = np.asarray(im.convert("L"))
        assert (pixels < 80).mean() > 0.02  # the dark stance bars are there


def test_three_and_four_pairs_walk_different_gaits(traces):
    """A 3-pair spider walks tripods (L1 R2 L3 together), a 4-pair one alternates L1 R2 L3 R4."""
    def together(swing, a, b):
        both = (swing[:, a] & swing[:, b]).sum()
        return both / max(1, min(swing[:, a].sum(), swing[:, b].sum()))

    s3 = spider_series(read_trace(str(traces[3])), 0)["swing"][60:]
    s4 = spider_series(read_trace(str(traces[4])), 0)["swing"][60:]
    assert s3.shape[1] == 6 and s4.shape[1] == 8
    for swing in (s3, s4):
        assert together(swing, 0, 1) == 0 and together(swing, 0, 2) == 0  # the gait invariant
        assert together(swing, 0, 3) > 0.3  # L1 and R2 step in phase
    assert together(s4, 0, 7) > 0.3  # L1 with R4: the fourth pair joins the wave


def test_series_and_intervals(traces):
    d = spider_series(read_trace(str(traces[4])), 0)
    assert d["legs"] == 8 and len(d["t"]) == 240
    assert np.all(d["tilt"] >= 0) and np.all(d["height"] > 0.2)
    assert np.all((d["speed"] >= 0) & (d["speed"] <= 2.0 + 1e-3))
    t = np.arange(6) * 0.5
    assert stance_intervals(t, np.array([1, 1, 0, 0, 1, 1], bool)) == [(-0.25, 1.0), (1.75, 1.0)]


def test_bad_traces_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"frame": 1, "t": 0.1, "spiders": []}\n{oops\n')
    for trace, out, words in ((tmp_path / "none.jsonl", "x.png", "no such trace file"),
                              (bad, "x.png", "line 2: not JSON"),
                              (bad, "x.gif", "expected a .png")):
        assert main(["plot", str(trace), "--out", str(tmp_path / out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and words in err and err.count("\n") == 1


def test_without_matplotlib_the_error_names_the_extra(traces, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["plot", str(traces[3]), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "matplotlib" in err and "arakne[plot]" in err and "Traceback" not in err
