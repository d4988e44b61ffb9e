"""The Rerun recording of a replay: the one module that logs, after the simulation is done.

Everything is logged from the finished ``SimTrace`` (and the plan), with a private ``MjData`` for
the link poses, so logging cannot change the simulation. Time is the ``sim_time`` timeline
(seconds); every time-varying stream is sent with ``send_columns``; static data once.

Entities::

    world/floor                      static ground line and step marks
    world/sim/<body>                 simulated robot: each body's pose (MuJoCo xpos/xquat) as a
                                     Transform3D, its capsules/boxes logged once beneath it
    world/plan/<body>                the planned pose, a ghost drawn GHOST_OFFSET beside it
    world/sim/contacts               centre of pressure of each loaded sole
    world/sim/grf                    ground-force arrows at those points (ARROW_SCALE m per N)
    plots/joints/<joint>/{sim,plan}  joint angles, rad
    plots/torque/<joint>/{sim,plan}  joint torques, N*m
    plots/grf/foot<i>/{sim,plan}     normal force of each sole, N
    events                           planned phases and detected events (TextLog)
    checks                           the check results at the end of the replay (TextLog)
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .checks import Validation
from .coordinates import ACTUATED_JOINTS
from .events import PART_NAMES
from .gaitfile import GaitPlan
from .mujoco_model import replay_model
from .reference import ACTUATOR_QPOS
from .trace import SimTrace

APPLICATION_ID = "biped_validation"
TIMELINE = "sim_time"
#: The 3D views are drawn at 200 Hz: smooth at any playback speed, a fifth of the 1 ms samples.
POSE_PERIOD = 0.005  # s
#: The planned ghost is drawn this far beside the simulated robot (out of the walking plane).
GHOST_OFFSET = np.array([0.0, 0.6, 0.0])  # m
ARROW_SCALE = 0.0005  # m per N: the robot's weight (440 N) is a 0.22 m arrow
SIM_COLOR = (230, 120, 60)
PLAN_COLOR = (120, 160, 230, 140)
FORCE_COLOR = (40, 200, 80)
BODIES = ("trunk", "thigh1", "shin1", "foot1", "thigh2", "shin2", "foot2")


def blueprint() -> rrb.Blueprint:
    """The review layout: 3D scene on the left; angles, torques, forces and events on the right."""
    joints = rrb.Tabs(*[rrb.TimeSeriesView(origin=f"plots/joints/{j}", name=f"angle {j}")
                        for j in ACTUATED_JOINTS], name="joint angles")
    torques = rrb.Tabs(*[rrb.TimeSeriesView(origin=f"plots/torque/{j}", name=f"torque {j}")
                         for j in ACTUATED_JOINTS], name="torques")
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="robot (sim) and plan (ghost)"),
                rrb.TextLogView(origin="events", name="phases and events"),
                row_shares=[3, 1]),
            rrb.Vertical(
                joints, torques,
                rrb.TimeSeriesView(origin="plots/grf", name="normal forces"),
                rrb.TextLogView(origin="checks", name="checks")),
            column_shares=[3, 2]),
        collapse_panels=True)


def _body_poses(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World position (m, nb, 3) and rotation quaternion xyzw (m, nb, 4) of every robot body
    (``BODIES``) at each of the configurations ``qpos`` (m, 9), from MuJoCo's kinematics."""
    data = mujoco.MjData(model)  # private: the simulation's data is never touched
    ids = [model.body(b).id for b in BODIES]
    pos = np.empty((qpos.shape[0], len(ids), 3))
    quat = np.empty((qpos.shape[0], len(ids), 4))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pos[i] = data.xpos[ids]
        quat[i] = data.xquat[ids]
    return pos, quat[..., [1, 2, 3, 0]]  # MuJoCo wxyz -> Rerun xyzw


def _log_body_shapes(rec: rr.RecordingStream, model: mujoco.MjModel, root: str, color) -> None:
    """Each body's geoms, once, in the body's own frame (the body entity carries the motion)."""
    for b in BODIES:
        body = model.body(b).id
        capsules, boxes = [], []
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != body:
                continue
            quat = model.geom_quat[g]
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, quat)
            xyzw = quat[[1, 2, 3, 0]]
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
                radius, half = model.geom_size[g][:2]
                start = model.geom_pos[g] - rot.reshape(3, 3)[:, 2] * half
                capsules.append((2 * half, radius, start, xyzw))
            elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                boxes.append((model.geom_size[g].copy(), model.geom_pos[g].copy(), xyzw))
        if capsules:
            rec.log(f"{root}/{b}/capsules", rr.Capsules3D(
                lengths=[c[0] for c in capsules], radii=[c[1] for c in capsules],
                translations=[c[2] for c in capsules], quaternions=[c[3] for c in capsules],
                colors=[color]), static=True)
        if boxes:
            rec.log(f"{root}/{b}/boxes", rr.Boxes3D(
                half_sizes=[x[0] for x in boxes], centers=[x[1] for x in boxes],
                quaternions=[x[2] for x in boxes], colors=[color], fill_mode="solid"), static=True)


def _time(t: np.ndarray) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))


def _log_poses(rec: rr.RecordingStream, trace: SimTrace) -> None:
    model = replay_model()
    every = max(1, int(round(POSE_PERIOD / trace.timestep)))
    idx = np.arange(0, trace.t.size, every)
    times = _time(trace.t[idx])
    for name, qpos, offset, color in (("sim", trace.qpos, np.zeros(3), SIM_COLOR),
                                      ("plan", trace.ref.qpos, GHOST_OFFSET, PLAN_COLOR)):
        root = f"world/{name}"
        _log_body_shapes(rec, model, root, color)
        pos, quat = _body_poses(model, qpos[idx])
        for j, b in enumerate(BODIES):
            rec.send_columns(f"{root}/{b}", indexes=[times], columns=rr.Transform3D.columns(
                translation=pos[:, j] + offset, quaternion=quat[:, j]))

    # Centres of pressure and ground-force arrows of the loaded soles.
    loaded = trace.foot_force[idx, :, 2] > 1.0
    counts = loaded.sum(axis=1)
    cops = trace.foot_cop[idx][loaded]
    forces = trace.foot_force[idx][loaded]
    rec.send_columns("world/sim/contacts", indexes=[times],
                     columns=rr.Points3D.columns(positions=cops).partition(lengths=counts))
    rec.send_columns("world/sim/grf", indexes=[times],
                     columns=rr.Arrows3D.columns(origins=cops, vectors=forces * ARROW_SCALE)
                     .partition(lengths=counts))
    rec.log("world/sim/contacts", rr.Points3D.from_fields(radii=[0.015], colors=[FORCE_COLOR]),
            static=True)
    rec.log("world/sim/grf", rr.Arrows3D.from_fields(colors=[FORCE_COLOR]), static=True)


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray, *,
            color, name: str) -> None:
    rec.log(path, rr.SeriesLines(colors=[color], names=[name]), static=True)
    rec.send_columns(path, indexes=[_time(t)], columns=rr.Scalars.columns(scalars=values))


def _log_series(rec: rr.RecordingStream, trace: SimTrace) -> None:
    t = trace.t
    q = trace.qpos[:, ACTUATOR_QPOS]
    for j, name in enumerate(ACTUATED_JOINTS):
        _series(rec, f"plots/joints/{name}/sim", t, q[:, j], color=SIM_COLOR, name="sim")
        _series(rec, f"plots/joints/{name}/plan", t, trace.ref.joint_q[:, j], color=PLAN_COLOR[:3],
                name="plan")
        _series(rec, f"plots/torque/{name}/sim", t, trace.torque[:, j], color=SIM_COLOR, name="sim")
        _series(rec, f"plots/torque/{name}/plan", t, trace.ref.torque[:, j], color=PLAN_COLOR[:3],
                name="plan (feedforward)")
    for f in (0, 1):
        _series(rec, f"plots/grf/foot{f + 1}/sim", t, trace.foot_force[:, f, 2],
                color=SIM_COLOR if f == 0 else (200, 60, 160), name=f"foot{f + 1} sim")
        _series(rec, f"plots/grf/foot{f + 1}/plan", t, trace.ref.grf[:, f, 1],
                color=PLAN_COLOR[:3] if f == 0 else (100, 100, 200), name=f"foot{f + 1} plan")


def _event_entries(plan: GaitPlan, trace: SimTrace, validation: Validation):
    """(time, text, level) of the planned phases and the detected events, time-sorted."""
    entries = []
    clock = "the sensed touchdown" if trace.clock == "event" else "the plan's clock"
    for k in range(trace.steps):
        entries.append((float(trace.step_start[k]), f"reference: step {k} starts on {clock}, "
                        f"double support (stance leg {1 if k % 2 == 0 else 2})", "DEBUG"))
        entries.append((float(trace.ss_start[k]), f"reference: step {k} single support "
                        f"(planned liftoff)", "DEBUG"))
    for ev in validation.events:
        if np.isfinite(ev.liftoff):
            entries.append((ev.liftoff, f"sim: step {ev.step} rear foot {ev.swing_leg} lifts off "
                            f"({(ev.liftoff - ev.planned_liftoff) * 1e3:+.1f} ms)", "INFO"))
        if np.isfinite(ev.forefoot):
            entries.append((ev.forefoot, f"sim: step {ev.step} forefoot impact, foot "
                            f"{ev.stance_leg} flat ({(ev.forefoot - ev.planned_forefoot) * 1e3:+.1f} ms)",
                            "INFO"))
        if np.isfinite(ev.touchdown):
            entries.append((ev.touchdown, f"sim: step {ev.step} foot {ev.swing_leg} touches down "
                            f"on its {ev.landing_part} ({(ev.touchdown - ev.planned_touchdown) * 1e3:+.1f} ms)",
                            "INFO"))
    for d in validation.dropouts:
        entries.append((d.start, f"sim: foot {d.foot} contact dropout: {d.load_before:.0f} N to none "
                        f"for {d.duration * 1e3:.0f} ms (the soft contact's, not the plan's)", "WARN"))
    # Debounced contact-part changes of each foot.
    part = validation.signals.part
    for f in (0, 1):
        change = np.flatnonzero(np.diff(part[:, f])) + 1
        for i in change:
            entries.append((float(trace.t[i]), f"sim: foot {f + 1} on its {PART_NAMES[int(part[i, f])]}",
                            "TRACE"))
    entries.sort(key=lambda e: e[0])
    return entries


def _log_text(rec: rr.RecordingStream, plan: GaitPlan, trace: SimTrace,
              validation: Validation) -> None:
    entries = _event_entries(plan, trace, validation)
    rec.send_columns("events", indexes=[_time([e[0] for e in entries])],
                     columns=rr.TextLog.columns(text=[e[1] for e in entries],
                                                level=[e[2] for e in entries]))
    end = trace.end_time
    texts = [f"{c.status.value.upper()}: {c.name}: {c.measured} (plan {c.planned}, tol {c.tolerance})"
             for c in validation.checks]
    levels = ["INFO" if c.passed else "ERROR" for c in validation.checks]
    rec.send_columns("checks", indexes=[_time(np.full(len(texts), end))],
                     columns=rr.TextLog.columns(text=texts, level=levels))


def _log_static(rec: rr.RecordingStream, plan: GaitPlan, trace: SimTrace) -> None:
    x_end = float(trace.qpos[:, 0].max()) + 0.5
    rec.log("world/floor", rr.LineStrips3D([[[-0.5, 0, 0], [x_end, 0, 0]],
                                            [[-0.5, GHOST_OFFSET[1], 0], [x_end, GHOST_OFFSET[1], 0]]],
                                           colors=[(90, 90, 90)]), static=True)
    marks = [[k * plan.step_length, 0.0, 0.0] for k in range(trace.steps + 1)]
    rec.log("world/floor/steps", rr.Points3D(marks, radii=[0.01], colors=[(90, 90, 90)],
                                             labels=[f"step {k}" for k in range(trace.steps + 1)]),
            static=True)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)


def record(plan: GaitPlan, trace: SimTrace, validation: Validation, *, rrd: str | Path | None = None,
           spawn: bool = False) -> rr.RecordingStream:
    """Log the replay; save it to ``rrd`` and/or open a viewer (``spawn``). Returns the stream."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"gait{plan.gait}_v{plan.speed:.3f}")
    sinks = []
    if rrd is not None:
        # Written under a temporary name beside it and renamed into place once closed.
        Path(rrd).parent.mkdir(parents=True, exist_ok=True)
        partial = Path(rrd).with_name(f".{Path(rrd).name}.tmp")
        sinks.append(rr.FileSink(str(partial)))
    if spawn:
        try:
            rr.spawn(connect=False)  # start a viewer; the gRPC sink below streams to it
            sinks.append(rr.GrpcSink())
        except Exception as exc:  # noqa: BLE001 - a missing viewer must not lose the replay
            logging.getLogger("validate").warning(f"validate: warning: could not open the Rerun "
                                                  f"viewer: {exc}")
    if sinks:
        rec.set_sinks(*sinks, default_blueprint=blueprint())
    else:
        rec = rr.RecordingStream(APPLICATION_ID, default_enabled=False)
    _log_static(rec, plan, trace)
    _log_poses(rec, trace)
    _log_series(rec, trace)
    _log_text(rec, plan, trace, validation)
    rec.flush()
    if rrd is not None:
        rec.disconnect()  # closes the file (writes its footer)
        os.replace(partial, rrd)
    return rec
