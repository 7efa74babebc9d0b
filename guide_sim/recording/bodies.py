"""The MuJoCo bodies of a recording: their geoms drawn once (static, in the body frame), the
pose of every moving body at each tick (buffered, sent as columns).

``world/robot/<body>``, ``world/visitor/<body>`` (guide_sim.recording.entities): one
``Transform3D`` (the body's world pose) per tick; the geoms are static children
``.../<body>/<geom>``. Bodies welded to the world get their pose once, static.
"""

from __future__ import annotations

import hashlib

import mujoco
import numba
import numpy as np
import rerun as rr

from guide_sim.common.rotations import xyzw_from_wxyz
from guide_sim.recording.entities import body_entity, geom_entity, sim_time_column
from guide_sim.recording.shapes import geom_shape
from guide_sim.recording.static_chunks import StaticLog, cached_chunks

STATE_FLUSH_TICKS = 3000
"""Body poses are buffered and sent as one column chunk per body every this many ticks
(60 s at 50 Hz; most trials send once, at close): one ``rr.log`` per body per tick costs
~90 us, a column send ~60 us whatever its rows. The buffer holds 56 bytes per body per tick
(1.2 MB for the robot and the visitor)."""


@numba.njit(numba.void(numba.float64[:, ::1], numba.float64[:, ::1], numba.intp[::1],
                       numba.float64[:, :, ::1], numba.float64[:, :, ::1], numba.int64),
            cache=True)
def _gather(xpos: np.ndarray, xquat: np.ndarray, ids: np.ndarray, pos: np.ndarray,
            quat: np.ndarray, row: int) -> None:
    """pos[row] = xpos[ids], quat[row] = xquat[ids] (two np.take calls, in one)."""
    for j in range(ids.size):
        b = ids[j]
        for k in range(3):
            pos[row, j, k] = xpos[b, k]
        for k in range(4):
            quat[row, j, k] = xquat[b, k]


def geometry_key(model: mujoco.MjModel) -> bytes:
    """A digest of what :func:`_draw_geoms` draws of ``model`` (names, geoms, materials,
    meshes, which bodies move): equal for models drawn alike."""
    h = hashlib.blake2b(digest_size=20)
    for a in (model.names, model.name_bodyadr, model.name_geomadr, model.geom_type,
              model.geom_size, model.geom_rgba, model.geom_matid, model.geom_group,
              model.geom_pos, model.geom_quat, model.geom_bodyid, model.geom_dataid,
              model.mat_rgba, model.mesh_vertadr, model.mesh_vertnum, model.mesh_faceadr,
              model.mesh_facenum, model.mesh_vert, model.mesh_face, model.body_weldid,
              model.body_mocapid):
        arr = np.ascontiguousarray(a)
        h.update(str((arr.dtype, arr.shape)).encode())
        h.update(arr.tobytes())
    return h.digest()


def _draw_geoms(log: StaticLog, model: mujoco.MjModel, bodies: list[int],
                names: dict[int, str], raw: dict[int, str]) -> None:
    """Every drawn geom of ``bodies``, static, in its body's frame."""
    drawn = set(bodies)
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b not in drawn:
            continue
        shape = geom_shape(model, g)
        if shape is None:
            continue
        ent = geom_entity(names[b], raw[b], model.geom(g).name or f"geom{g}")
        log.log(ent, rr.Transform3D(translation=model.geom_pos[g],
                                    quaternion=xyzw_from_wxyz(model.geom_quat[g])),
                shape, static=True)


class BodyPoses:
    """The bodies of ``model`` in ``rec``: draws every drawn geom once, in its body's frame
    (static chunks built once per model geometry, guide_sim.recording.static_chunks), and
    precomputes which bodies move (their pose is buffered per tick) and which are welded
    to the world (logged once). Bodies of the world itself and those named in ``skip`` are
    not drawn."""

    def __init__(self, rec: rr.RecordingStream, model: mujoco.MjModel,
                 skip: frozenset[str] = frozenset()) -> None:
        self._rec = rec
        self.nbody = int(model.nbody)
        raw = {b: model.body(b).name or f"body{b}" for b in range(model.nbody)}
        bodies = sorted({int(b) for b in model.geom_bodyid if b != 0 and raw[int(b)] not in skip})
        names = {b: body_entity(raw[b]) for b in bodies}
        rec.send_chunks(cached_chunks(("geoms", geometry_key(model), skip),
                                      lambda log: _draw_geoms(log, model, bodies, names, raw)))
        # A body welded to the world (no joint on its chain, not mocap) never moves.
        moving = [b for b in bodies
                  if model.body_weldid[b] != 0 or model.body_mocapid[b] >= 0]
        fixed = [b for b in bodies if b not in moving]
        if fixed:
            data = mujoco.MjData(model)
            mujoco.mj_kinematics(model, data)
            for b in fixed:
                rec.log(names[b], rr.Transform3D(
                    translation=data.xpos[b], quaternion=xyzw_from_wxyz(data.xquat[b])),
                    static=True)
        self._moving_ids = np.array(moving, dtype=np.intp)
        self._moving_paths = [names[b] for b in moving]
        nb = len(moving)
        self._times = np.zeros(STATE_FLUSH_TICKS)
        self._pos = np.zeros((STATE_FLUSH_TICKS, nb, 3))
        self._quat_wxyz = np.zeros((STATE_FLUSH_TICKS, nb, 4))
        self._n_buffered = 0
        self._data: mujoco.MjData | None = None
        self._xpos = self._xquat = np.zeros((0, 0))

    def add(self, sim_time: float, data: mujoco.MjData) -> bool:
        """Buffer the pose of every moving body at ``sim_time`` [s] (one compiled gather into
        preallocated arrays); True once the buffer is full (then :meth:`flush`)."""
        if data is not self._data:  # MjData's arrays are views of its buffer: taken once
            xpos = data.xpos
            if xpos.shape[0] != self.nbody:
                raise ValueError(f"data has {xpos.shape[0]} bodies, the model {self.nbody}")
            self._data, self._xpos, self._xquat = data, xpos, data.xquat
        i = self._n_buffered
        self._times[i] = sim_time
        _gather(self._xpos, self._xquat, self._moving_ids, self._pos, self._quat_wxyz, i)
        self._n_buffered = i + 1
        return self._n_buffered == STATE_FLUSH_TICKS

    def flush(self) -> None:
        """Send the buffered poses, one column chunk per body."""
        n = self._n_buffered
        if n == 0 or len(self._moving_paths) == 0:
            self._n_buffered = 0
            return
        times = [sim_time_column(self._times[:n])]
        nb = len(self._moving_paths)
        # Body-major, so each body's rows are contiguous: every body's converted at once
        # (float32, value by value as body by body would) and each body's column a slice.
        pos = np.ascontiguousarray(self._pos[:n].transpose(1, 0, 2)).reshape(nb * n, 3)
        quat = np.ascontiguousarray(xyzw_from_wxyz(self._quat_wxyz[:n]).transpose(1, 0, 2)
                                    ).reshape(nb * n, 4)
        trans_all = rr.components.Translation3DBatch(pos).as_arrow_array()
        quat_all = rr.components.RotationQuatBatch(quat).as_arrow_array()
        # Built from component batches directly: ~3x cheaper than Transform3D.columns().
        d_trans = rr.Transform3D.descriptor_translation()
        d_quat = rr.Transform3D.descriptor_quaternion()
        for j, ent in enumerate(self._moving_paths):
            self._rec.send_columns(ent, indexes=times, columns=[
                rr.ComponentColumn(d_trans, rr.components.Translation3DBatch(
                    trans_all.slice(j * n, n))),
                rr.ComponentColumn(d_quat, rr.components.RotationQuatBatch(
                    quat_all.slice(j * n, n))),
            ])
        self._n_buffered = 0
