"""What the recording defers or builds once reads back as logging it row by row would have:
pointing rows worked out when sent, static chunks built once per scene and model."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from guide_sim.perception.pointing import Ray, ray_hit
from guide_sim.recording.entities import SIM_TIME
from guide_sim.recording.pointing_drawing import ray_hits
from guide_sim.recording.static_scene import log_static_scene
from guide_sim.recording.writer import Recorder
from guide_sim.scene import Scene, load_scene
from guide_sim.sim.world import build_model


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_scene("scene1")


def _rays(scene: Scene, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Rays from arm height inside the hall, half of them aimed at a board's panel."""
    rng = np.random.default_rng(seed)
    w, h = scene.hall_size
    o = np.column_stack([rng.uniform(0.5, w - 0.5, n), rng.uniform(0.5, h - 0.5, n),
                         rng.uniform(0.8, 1.6, n)])
    targets = np.array([b.panel_center(scene.hall) for b in scene.boards])
    aimed = targets[rng.integers(len(targets), size=n)] + rng.normal(0.0, 0.3, (n, 3))
    d = np.where(np.arange(n)[:, None] % 2 == 0, aimed - o, rng.normal(size=(n, 3)))
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def test_ray_hits_is_ray_hit_row_by_row(scene: Scene) -> None:
    o, d = _rays(scene, 3000)
    rows = [ray_hit(Ray(o[i], d[i]), scene) for i in range(len(o))]
    assert {h.surface for h in rows} == {"board", "floor", "wall"}
    ref = np.array([h.xyz for h in rows])
    hits = ray_hits(o, d, scene)
    np.testing.assert_allclose(hits, ref, rtol=0.0, atol=1e-12)
    assert np.array_equal(hits.astype(np.float32), ref.astype(np.float32))


def _timed(path: Path, entity: str, component: str) -> list[tuple[int, object]]:
    out = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        rb = chunk.to_record_batch()
        if component in rb.schema.names:
            out += zip(rb.column(SIM_TIME).cast("int64").to_pylist(),
                       rb.column(component).to_pylist(), strict=True)
    return sorted(out, key=lambda tv: tv[0])


def test_pointing_rows_read_back_with_their_clears(tmp_path: Path, scene: Scene) -> None:
    """Two gestures, the second still under way at close: every row where it was logged,
    drawn to where its ray lands, each gesture cleared when it ended."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    o, d = _rays(scene, 6, seed=1)
    bias = Ray(np.zeros(3), np.array([0.0, 1.0, 0.0]))  # the reader turns every ray to +y
    times = [1.0, 1.02, 1.04, 3.0, 3.02, 3.04]
    path = tmp_path / "p.rrd"
    with Recorder(path, model, scene) as rec:
        for i, t in enumerate(times):
            rec.log_pointing(t, Ray(o[i], d[i]), aim=o[i] + 1.0,
                             reader=lambda ray: Ray(ray.origin, bias.direction))
            if i == 2:
                rec.log_pointing(2.0)
    lands = np.array([ray_hit(Ray(o[i], d[i]), scene).xyz for i in range(6)])
    seen = np.array([ray_hit(Ray(o[i], bias.direction), scene).xyz for i in range(6)])
    ns = [round(t * 1e9) for t in times]
    ray = _timed(path, "/world/pointing/ray", "Arrows3D:vectors")
    assert [t for t, _ in ray] == ns
    np.testing.assert_allclose(np.array([v[0] for _, v in ray]), lands - o, atol=1e-5)
    origins = _timed(path, "/world/pointing/ray", "Arrows3D:origins")
    np.testing.assert_allclose(np.array([v[0] for _, v in origins]), o, atol=1e-6)
    aim = _timed(path, "/world/pointing/aim", "Points3D:positions")
    np.testing.assert_allclose(np.array([v[0] for _, v in aim]), o + 1.0, atol=1e-6)
    perceived = _timed(path, "/world/pointing/perceived", "Points3D:positions")
    np.testing.assert_allclose(np.array([v[0] for _, v in perceived]), seen, atol=1e-5)
    assert [v for _, v in _timed(path, "/world/pointing/perceived", "Points3D:labels")] == \
        [["perceived"]] * 6
    assert _timed(path, "/world/pointing", "Clear:is_recursive") == [(2_000_000_000, [True])]


def _static(path: Path) -> dict[tuple[str, str], object]:
    out = {}
    for chunk in RrdReader(path).stream():
        if chunk.is_static and chunk.entity_path != "/__properties":
            rb = chunk.to_record_batch()
            for name in rb.schema.names:
                if name != "rerun.controls.RowId":
                    out[(chunk.entity_path, name)] = rb.column(name).to_pylist()
    return out


def test_static_chunks_are_what_rr_log_logs(tmp_path: Path, scene: Scene) -> None:
    """The hall logged call by call, and two recordings (built, then from the cache) of the
    hall and the robot's and visitor's bodies."""
    rec = rr.RecordingStream("guide-sim", default_enabled=True)
    stream = rr.binary_stream(recording=rec)
    log_static_scene(rec, scene)
    rec.flush()
    data = stream.read() or b""
    rec.disconnect()
    (tmp_path / "log.rrd").write_bytes(data + (stream.read(flush=False) or b""))
    model = build_model(scene)
    for name in ("a.rrd", "b.rrd"):
        Recorder(tmp_path / name, model, scene).close()
    logged, a, b = (_static(tmp_path / n) for n in ("log.rrd", "a.rrd", "b.rrd"))
    assert a == b
    assert logged and all(a[k] == v for k, v in logged.items())
    assert any(e.startswith("/world/robot/") for e, _ in a)
