"""`guide-sim show`: the scene map's extent, its two paths, the PNG and bad output paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from guide_sim import cli
from guide_sim.plots.hall import FIGURE_DPI
from guide_sim.plots.scene_map import path_length, scene_map_figure, visitor_shortest_path
from guide_sim.scene import SCENES_DIR, Scene, load_scene
from planner.cost import GuidingMap
from planner.paths import resample
from tests.hostile import GOOD, run_cli


def _dense(points: np.ndarray) -> np.ndarray:
    return resample(points, 0.05)


@pytest.fixture(scope="module")
def wide_scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """scene1 in a larger hall (20 m x 15 m), so the extent test is not about 16 x 12 only."""
    text = (SCENES_DIR / "scene1.toml").read_text().replace("size = [16.0, 12.0]",
                                                            "size = [20.0, 15.0]")
    path = tmp_path_factory.mktemp("scenes") / "wide.toml"
    path.write_text(text)
    return load_scene(path)


@pytest.mark.parametrize("name", ["scene1", "scene2", "scene3", "wide"])
def test_map_axes_cover_the_scene(scenes: dict[str, Scene], wide_scene: Scene,
                                  name: str) -> None:
    import matplotlib.pyplot as plt

    scene = wide_scene if name == "wide" else scenes[name]
    fig = scene_map_figure(scene, clearance=True)
    try:
        ax = fig.axes[0]
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        w, h = scene.hall_size
        assert x0 <= 0 and x1 >= w and y0 <= 0 and y1 >= h
        assert x1 - x0 <= w + 2 and y1 - y0 <= h + 2  # the hall fills the axes
        assert len(fig.axes) == 2  # the map and the clearance colour bar
    finally:
        plt.close(fig)


@pytest.mark.parametrize("name", ["scene1", "scene2", "scene3"])
def test_visitor_shortest_path_ignores_avoid_areas_target_path_does_not(
        scenes: dict[str, Scene], name: str) -> None:
    scene = scenes[name]
    layout = scene.layout
    start = np.array(scene.task.human_start)
    alone = visitor_shortest_path(layout, start)
    np.testing.assert_allclose(alone[0], start)
    np.testing.assert_allclose(alone[-1], layout.destination_xy)
    assert layout.lookup(layout.free_human, _dense(alone)).all()  # collision-free
    straight = float(np.linalg.norm(layout.destination_xy - start))
    target = GuidingMap(layout).target_path(start, 1.2).points
    assert straight <= path_length(alone) <= path_length(target) + 1e-9
    assert not scene.in_avoid(_dense(target)[1:]).any()
    if name in ("scene1", "scene3"):  # an avoid area lies across the direct route
        assert scene.in_avoid(_dense(alone)).any()
        assert path_length(alone) < path_length(target)


def test_show_writes_the_png(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "map.png"
    assert cli.main(["show", "scene2", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    with Image.open(out) as img:
        assert img.format == "PNG"
        assert img.size == (10 * FIGURE_DPI, 8 * FIGURE_DPI)
        plain = np.asarray(img.convert("RGB"))
    assert cli.main(["show", "scene2", "-o", str(tmp_path / "c.png"), "--clearance"]) == 0
    with Image.open(tmp_path / "c.png") as img:
        shaded = np.asarray(img.convert("RGB"))
    assert np.abs(plain.astype(int) - shaded.astype(int)).mean() > 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.png", "map.png"]


@pytest.mark.parametrize(("target", "needle"), [
    ("{d}", "is a directory"),
    ("{d}/map.jpg", "expected a .png"),
    ("{d}/missing/map.png", "does not exist"),
    ("{scene}", "--output"),
])
def test_show_bad_output_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture,
                                               target: str, needle: str) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text((SCENES_DIR / "scene1.toml").read_text())
    assert cli.main(["show", str(scene), "-o", target.format(d=tmp_path, scene=scene)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# --- hostile: names the font cannot draw ------------------------------------------------------

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "S.toml").write_text(SHORT)
    return tmp_path


@pytest.mark.hostile
def test_show_with_names_the_font_cannot_draw_is_one_warning(workdir):
    """W10: matplotlib's glyph warnings become one line."""
    (workdir / "u.toml").write_text(GOOD.replace('name = "A"', 'name = "展板A"'))
    code, _out, err = run_cli(["show", "u.toml", "-o", "u.png"])
    assert code == 0 and (workdir / "u.png").exists()
    lines = err.strip().splitlines()
    assert len(lines) <= 1 and "Traceback" not in err, err  # none if a CJK font is installed
    if lines:
        assert lines[0].startswith("guide-sim: warning: u.png:") and "展" in lines[0]
