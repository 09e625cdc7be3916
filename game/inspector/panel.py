"""The inspector window (ImGui): the selected spider's level keys, the terrain, the pipeline, live plots.

Every widget reads its value from :class:`~game.inspector.model.Inspector`
and hands an edit back to it; the model checks and applies it.  Sliders are
clamped to the schema's range (``always_clamp``, also for Ctrl+click typing).
"""

from __future__ import annotations

import numpy as np
from arakne.game.inspector.model import RIG_REPLACES, Inspector, Param, Rejected
from arakne.systems.rhythm import GALLOP, GAITS
from imgui_bundle import imgui, implot

__all__ = ["PANEL_WIDTH", "draw_panel", "draw_progress"]

PANEL_WIDTH = 430
CLAMP = imgui.SliderFlags_.always_clamp.value
RED = imgui.ImVec4(1.0, 0.45, 0.4, 1.0)
DIM = imgui.ImVec4(0.7, 0.74, 0.8, 1.0)
STANCE = imgui.ImVec4(0.93, 0.78, 0.45, 1.0)
GALLOP_SHADE = imgui.ImVec4(0.35, 0.55, 0.85, 0.25)
GAIT_CHANGE = imgui.ImVec4(0.45, 0.7, 1.0, 0.9)


def _label(p: Param, leg: int | None = None) -> str:
    return f"{p.key}##{p.path}" + ("" if leg is None else f"[{leg}]")


def _tidy(value):
    """A slider's float32 value as the number it shows (0.5, not 0.5000000074505806)."""
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, list):
        return [_tidy(v) for v in value]
    return value


def _edit(model: Inspector, p: Param, s: int, leg: int | None = None) -> None:
    """One widget for one key (of rig leg ``leg``); an edit goes through the model (which may refuse or clamp it)."""
    v = model.value(p, s, leg)
    tag = p.path if leg is None else f"{p.path}[{leg}]"
    changed, new = False, v
    if p.kind == "bool":
        changed, new = imgui.checkbox(_label(p, leg), bool(v))
    elif p.kind == "choice":
        idx = list(p.choices).index(v)
        ch, i = imgui.combo(_label(p, leg), idx, [str(c) for c in p.choices])
        changed, new = ch, p.choices[i]
    elif p.kind == "int":
        if p.key == "seed":
            changed, new = imgui.input_int(_label(p, leg), int(v))
        else:
            lo, hi = p.slider_span(v)
            changed, new = imgui.slider_int(_label(p, leg), int(v), int(lo), int(hi), "%d", CLAMP)
    elif p.kind == "float":
        lo, hi = p.slider_span(v)
        changed, new = imgui.slider_float(_label(p, leg), float(v), float(lo), float(hi), "%.3f", CLAMP)
    elif p.kind == "vector":
        lo, hi = p.slider_span(v)
        fn = {2: imgui.slider_float2, 3: imgui.slider_float3}.get(len(v))
        if fn is not None:
            arg = imgui.ImVec2(*v) if len(v) == 2 else list(v)
            changed, out = fn(_label(p, leg), arg, float(lo), float(hi), "%.2f", CLAMP)
            new = [out.x, out.y] if len(v) == 2 else list(out)
    elif p.kind == "list":
        lo, hi = p.slider_span(v)
        new = list(v)
        imgui.text(f"{p.key} ({len(v)})")
        for i, item in enumerate(v):
            ch, x = imgui.slider_float(f"  {i + 1}##{tag}{i}", float(item), float(lo), float(hi), "%.3f", CLAMP)
            if ch:
                new[i], changed = x, True
        if len(v) < p.max_len:
            if imgui.small_button(f"+ bone##{tag}"):
                new, changed = list(v) + [v[-1]], True
            imgui.same_line()
        if len(v) > p.min_len and imgui.small_button(f"- bone##{tag}"):
            new, changed = list(v)[:-1], True
    if imgui.is_item_hovered() and p.help:
        imgui.set_tooltip(p.help)
    if changed:
        new = _tidy(new)
        try:
            model.set(p, new, s, leg)
        except Rejected:
            pass  # model.message says why; the value stays as it was


def _section(model: Inspector, name: str, title: str, s: int, open_: bool = False, skip=()) -> None:
    flags = imgui.TreeNodeFlags_.default_open.value if open_ else 0
    if imgui.collapsing_header(title, flags):
        imgui.push_item_width(-150)
        for p in model.sections[name]:
            if p.key not in skip:
                _edit(model, p, s)
        imgui.pop_item_width()


def _rig(model: Inspector, s: int) -> None:
    """A rig's legs, one tree node each: root, rest, bones and pole of that leg."""
    n = model.rig_legs(s)
    if not imgui.collapsing_header(f"Rig: {n} legs", imgui.TreeNodeFlags_.default_open.value):
        return
    imgui.push_item_width(-150)
    for leg in range(n):
        root = model.value("rig.root", s, leg)
        side = "L" if root[0] > 0 else "R" if root[0] < 0 else "C"
        if imgui.tree_node(f"leg {leg} ({side}, z {root[2]:.2f})##rigleg{leg}"):
            for p in model.sections["rig"]:
                _edit(model, p, s, leg)
            imgui.tree_pop()
    imgui.pop_item_width()


def _pipeline(model: Inspector) -> None:
    if not imgui.collapsing_header("Pipeline"):
        return
    for name, owner, enabled in model.systems():
        ch, on = imgui.checkbox(f"{name}##system", enabled)
        imgui.same_line()
        imgui.text_colored(DIM, f"({owner})")
        if ch:
            model.set_enabled(name, on)


def _stance_runs(t, swing):
    """For each leg, the (start, end) times of its runs of planted frames; one diff for all legs."""
    legs = swing.shape[1]
    pad = np.zeros((legs, 1), np.int8)
    edges = np.diff(np.hstack([pad, (~swing).T.astype(np.int8), pad]), axis=1)
    s_leg, s_at = np.nonzero(edges == 1)   # sorted by leg, then frame
    _, e_at = np.nonzero(edges == -1)
    runs = [[] for _ in range(legs)]
    for leg, a, b in zip(s_leg.tolist(), t[s_at].tolist(), t[e_at - 1].tolist()):
        runs[leg].append((a, b))
    return runs


def gait_runs(t, gait):
    """(start, end, gait number) of each run of one gait in use, in the units of ``t``."""
    if len(t) == 0:
        return []
    cut = np.flatnonzero(np.diff(gait) != 0) + 1
    starts, ends = np.r_[0, cut], np.r_[cut, len(t)] - 1
    return [(float(t[a]), float(t[b]), int(gait[a])) for a, b in zip(starts, ends)]


def gait_title(t, gait) -> str:
    """The gait plot's title: the gait in use now and the changes seen."""
    runs = gait_runs(t, gait)
    now = GAITS[runs[-1][2]] if runs else "walk"
    changes = len(runs) - 1 if runs else 0
    return (f"gait: {now} (stance bars, swing gaps; gallop shaded, "
            f"{changes} change{'s' if changes != 1 else ''})###gait")


def _gait_plot(history, size, names=None) -> None:
    """Each leg's stance as a bar, swing as a gap, front legs on top (a Hildebrand gait diagram);
    the spans of a gallop shaded and each change of gait a line."""
    t = history.series("t")
    swing = history.series("swing")
    gait = history.series("gait")
    legs = history.legs
    if implot.begin_plot(gait_title(t, gait), size,
                         implot.Flags_.no_legend.value | implot.Flags_.no_mouse_text.value
                         | implot.Flags_.no_inputs.value):
        implot.setup_axes("t (s)", "", 0, 0)
        implot.setup_axis_limits(implot.ImAxis_.y1.value, 0.0, float(max(legs, 1)), implot.Cond_.always.value)
        if len(t) >= 2 and legs:
            implot.setup_axis_limits(implot.ImAxis_.x1.value, float(t[0]), float(t[-1]), implot.Cond_.always.value)
            if names is None or len(names) != legs:
                names = [f"{'LR'[i % 2]}{i // 2 + 1}" for i in range(legs)]
            implot.setup_axis_ticks(implot.ImAxis_.y1.value, np.arange(legs, dtype=np.float64)[::-1] + 0.5,
                                    names)
            implot.setup_finish()
            draw = implot.get_plot_draw_list()
            implot.push_plot_clip_rect()
            shade = imgui.get_color_u32(GALLOP_SHADE)
            for k, (a, b, g) in enumerate(gait_runs(t, gait)):
                if g == GALLOP:
                    draw.add_rect_filled(implot.plot_to_pixels(a, float(legs)), implot.plot_to_pixels(b, 0.0), shade)
                if k:  # a change of gait
                    draw.add_line(implot.plot_to_pixels(a, float(legs)), implot.plot_to_pixels(a, 0.0),
                                  imgui.get_color_u32(GAIT_CHANGE), 2.0)
            colour = imgui.get_color_u32(STANCE)
            for i, runs in enumerate(_stance_runs(t, swing[:, :legs])):
                y = float(legs - 1 - i)
                for a, b in runs:
                    p0 = implot.plot_to_pixels(a, y + 0.85)
                    p1 = implot.plot_to_pixels(b, y + 0.15)
                    draw.add_rect_filled(p0, p1, colour)
            implot.pop_plot_clip_rect()
        implot.end_plot()


def _line_plot(title: str, t, series: dict, size, y_label: str) -> None:
    if implot.begin_plot(title, size, implot.Flags_.no_mouse_text.value | implot.Flags_.no_inputs.value):
        implot.setup_axes("t (s)", y_label, implot.AxisFlags_.auto_fit.value, implot.AxisFlags_.auto_fit.value)
        implot.setup_legend(implot.Location_.north_west.value, implot.LegendFlags_.no_highlight_item.value)
        if len(t) >= 2:
            step = max(1, len(t) // 200)  # a point every few frames is plenty at this size
            for name, ys in series.items():
                implot.plot_line(name, np.ascontiguousarray(t[::step]),
                                 np.ascontiguousarray(ys[::step], dtype=np.float64))
        implot.end_plot()


def _leg_names(game) -> list[str] | None:
    """The selected spider's legs named by side and place (``L1``, ``R2``, ``C1``: :func:`game.rig.leg_labels`)."""
    from arakne.game.rig import leg_labels

    c = game.sim.crowd
    if c.n_spiders == 0:
        return None
    s = min(game.selected, c.n_spiders - 1)
    return leg_labels(c.root_local[int(c.leg_start[s]): int(c.leg_start[s] + c.leg_count[s])])


def draw_plots(game, x: float, y: float, width: float, height: float) -> None:
    """The live plots, side by side in a window along the bottom: gait, body, stage times."""
    history = game.history
    imgui.set_next_window_pos(imgui.ImVec2(x, y), imgui.Cond_.always.value)
    imgui.set_next_window_size(imgui.ImVec2(width, height), imgui.Cond_.always.value)
    imgui.set_next_window_bg_alpha(0.85)
    flags = (imgui.WindowFlags_.no_move.value | imgui.WindowFlags_.no_resize.value
             | imgui.WindowFlags_.no_collapse.value | imgui.WindowFlags_.no_scrollbar.value)
    imgui.begin(f"Live plots: spider {min(game.selected, max(game.sim.crowd.n_spiders - 1, 0)) + 1}", None, flags)
    h = height - 40
    w = (width - 32) / 3.0
    t = history.series("t")
    _gait_plot(history, imgui.ImVec2(w * 1.2, h), _leg_names(game))
    imgui.same_line()
    _line_plot("body", t, {"height over ground (m)": history.series("height"),
                           "tilt (deg/10)": history.series("tilt") / 10.0}, imgui.ImVec2(w * 0.9, h), "")
    imgui.same_line()
    stage = history.series("stage_ms")
    _line_plot("ms per stage", t,
               {name: stage[:, i] for i, name in enumerate(history.stages)
                if i < stage.shape[1] and name != "render"}, imgui.ImVec2(w * 0.9, h), "ms")
    imgui.end()


def draw_panel(game) -> None:
    """The inspector window at the right edge of the game's window."""
    model: Inspector = game.inspector
    sim = game.sim
    s = min(game.selected, max(sim.crowd.n_spiders - 1, 0))
    h = float(game.height)
    imgui.set_next_window_pos(imgui.ImVec2(game.width - PANEL_WIDTH - 8, 8), imgui.Cond_.always.value)
    imgui.set_next_window_size(imgui.ImVec2(PANEL_WIDTH, h - 16), imgui.Cond_.always.value)
    imgui.set_next_window_bg_alpha(0.88)
    flags = (imgui.WindowFlags_.no_move.value | imgui.WindowFlags_.no_resize.value
             | imgui.WindowFlags_.no_collapse.value)
    imgui.begin("Inspector (F1)", None, flags)
    n = sim.crowd.n_spiders
    imgui.text(f"spider {s + 1} of {n}" + ("   (Tab or a click picks another)" if n > 1 else ""))
    imgui.text_colored(DIM, f"Ctrl+S saves to {game.save_path}")
    if model.message:
        imgui.push_text_wrap_pos(0.0)
        imgui.text_colored(RED, model.message)
        imgui.pop_text_wrap_pos()
    if n:
        _section(model, "body", "Body", s)
        rig = model.rig_legs(s) > 0
        _section(model, "legs", "Legs", s, open_=True, skip=RIG_REPLACES if rig else ())
        if rig:
            _rig(model, s)
        _section(model, "mover", "Mover", s)
    _section(model, "terrain", "Terrain", s, open_=model.terrain_spec.kind == "plane")
    if model.terrain_spec.kind == "noise":
        _section(model, "noise", "Terrain noise", s, open_=True)
    _pipeline(model)
    imgui.end()
    plots_h = min(250.0, 0.36 * h)
    draw_plots(game, 8, h - plots_h - 44, max(300.0, game.width - PANEL_WIDTH - 24), plots_h)


def draw_progress(width: int, height: int, fraction: float, text: str) -> None:
    """A centred window with a progress bar (the first run's kernel compilation)."""
    w = min(520.0, width - 40.0)
    imgui.set_next_window_pos(imgui.ImVec2((width - w) / 2, height / 2 - 50), imgui.Cond_.always.value)
    imgui.set_next_window_size(imgui.ImVec2(w, 0), imgui.Cond_.always.value)
    flags = (imgui.WindowFlags_.no_decoration.value | imgui.WindowFlags_.no_move.value
             | imgui.WindowFlags_.no_inputs.value)
    imgui.begin("progress", None, flags)
    imgui.text("Arakne")
    imgui.text_colored(DIM, text)
    imgui.progress_bar(float(min(max(fraction, 0.0), 1.0)), imgui.ImVec2(-1, 0))
    imgui.end()
