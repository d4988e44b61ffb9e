"""The controller file runs elsewhere: a loop written from docs/controller.md alone (numpy and
MuJoCo, none of the validator's controller, servo or rollout code) drives the same robot from
the same state with a file written by the validator, and follows the replay's trajectory."""

import json

import mujoco
import numpy as np
import pytest

from validate.controller import load_controller, save_controller
from validate.mujoco_model import motor_model, replay_model
from validate.replay import ReplayOptions, controller_for, replay

#: rad or m: the two runs differ only in how the matrix products are summed (a few ulps a
#: sample), which the closed loop does not amplify beyond this over the replayed steps.
AGREEMENT = 1e-9
STEPS = 2


def _events(model, data, soles, toes, points):
    """docs/controller.md's event signals as the sample just run ended: each sole's normal load
    on the floor, each toe's height, each sole point's x."""
    load = np.zeros(2)
    force = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        for f, geom in enumerate(soles):
            if geom in (c.geom1, c.geom2):
                mujoco.mj_contactForce(model, data, i, force)
                load[f] += force[0]
    return np.concatenate([load, data.site_xpos[toes, 2], data.site_xpos[points, 0]])


def run_file(path, model, qpos0, qvel0):  # noqa: C901 - one function, read as the document reads
    """The trajectory (qpos at the start of every sample) of the controller file at ``path``."""
    archive = np.load(path)
    meta = json.loads(bytes(archive["meta"]).decode())
    tables = {p: {key[len(p) + 1:]: archive[key] for key in archive.files if key.startswith(p + "_")}
              for p in ("ds", "ss")}
    swap_x, swap_u = np.array(meta["swap_state"]), np.array(meta["swap_torque"])
    delay, planned = meta["delay_samples"], meta["planned_samples"]
    guard, late, limit = meta["guard_fraction"], meta["late_samples"], np.array(meta["torque_limits"])
    soles = [model.geom(f"foot{i}_sole").id for i in (1, 2)]
    toes = [model.site(f"toe{i}").id for i in (1, 2)]
    points = [model.site(f"sole{i}").id for i in (1, 2)]
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos0, qvel0
    mujoco.mj_forward(model, data)
    signals = [_events(model, data, soles, toes, points)]
    measured, sent, used, trajectory = [], [], [], []
    step, phase, k0, anchor, end, k = 0, "ds", 0, signals[0][4], None, 0
    legs = {0: [2, 3, 4, 5], 1: [2, 6, 7, 8]}  # a sole's pitch: trunk pitch plus its leg's angles
    pitch_sum, pitch_count = np.zeros(2), np.zeros(2)
    geometry, prior = meta["legs"], meta["offset_prior"]
    closure_rows = []                              # (g, z) of each double support read
    closure_z, closure_y, closure_n = 0.0, np.zeros(18), 0
    estimate = np.zeros(6)

    def lower_corner(x, leg):
        """z of leg's lower corner below the hip and its gradient by the leg's three angles."""
        a1 = x[2] + x[legs[leg][1]]
        a2 = a1 + x[legs[leg][2]]
        a3 = a2 + x[legs[leg][3]]
        base = -geometry["thigh"] * np.cos(a1) - geometry["shank"] * np.cos(a2)
        heel, toe = (base + px * np.sin(a3) + pz * np.cos(a3) for px, pz in (geometry["heel"], geometry["toe"]))
        px, pz = geometry["heel"] if heel <= toe else geometry["toe"]
        d_ankle = px * np.cos(a3) - pz * np.sin(a3)
        d_knee = geometry["shank"] * np.sin(a2) + d_ankle
        return min(heel, toe), np.array([geometry["thigh"] * np.sin(a1) + d_knee, d_knee, d_ankle])

    def closure(x):
        (z1, g1), (z2, g2) = lower_corner(x, 0), lower_corner(x, 1)
        return z1 - z2, np.concatenate([g1, -g2])

    def row(s, p, i, a, name):
        """The (relabelled, anchored) row ``name`` of sample i of phase p on step s."""
        value = tables[p][name][min(i, len(tables[p][name]) - 1)]
        if s % 2:
            value = {"reference": lambda v: v[swap_x], "feedforward": lambda v: v[swap_u],
                     "gain": lambda v: v[swap_u][:, swap_x], "a": lambda v: v[swap_x][:, swap_x],
                     "b": lambda v: v[swap_x][:, swap_u], "u_nominal": lambda v: v[swap_u]}[name](value)
        if name == "reference":
            value = value.copy()
            value[0] += a
        return value

    def begin(start, new_phase, new_step, new_anchor):
        nonlocal phase, step, k0, anchor
        phase, step, k0, anchor = new_phase, new_step, start, new_anchor
        for j in range(start, k):
            used[j] = (step, phase, j - start, anchor)

    while end is None or k < end:
        trajectory.append(data.qpos.copy())
        measured.append(np.concatenate([data.qpos, data.qvel]))
        m = max(k - delay, 0)
        y, e = measured[m], signals[m]
        stance = 0 if step % 2 == 0 else 1
        i_now, i_seen, n = k - k0, m - k0, planned[phase]
        if end is None and phase == "ds":
            if meta["gait"] == 1 or meta["clock"] == "plan":
                if i_now >= n:
                    begin(k, "ss", step, anchor)
            elif i_seen >= guard * n and e[2 + stance] <= meta["forefoot_height"]:
                begin(m, "ss", step, anchor)
            elif i_now >= n + late:
                begin(k, "ss", step, anchor)
        elif end is None:
            swing = 1 - stance
            if meta["clock"] == "plan":
                if i_now >= n:
                    begin(k, "ds", step + 1, anchor + meta["step_length"])
            elif i_seen >= guard * n and e[swing] > meta["touchdown_load"]:
                j = m
                while j > k0 and signals[j - 1][swing] >= meta["touchdown_onset"]:
                    j -= 1
                begin(j, "ds", step + 1, signals[j][4 + swing])
            elif i_now >= n + late:
                begin(k, "ds", step + 1, anchor + meta["step_length"])
            if phase == "ds" and step == STEPS:
                end = k0 + round(0.05 / meta["period"])
        used.append((step, phase, k - k0, anchor))
        s, p, i, a = used[k]
        r = row(s, p, i, a, "reference")
        if "flat" in tables["ds"]:
            sm, pm, im, am = used[m]
            flags = tables[pm]["flat"][min(im, len(tables[pm]["flat"]) - 1)]
            flags = flags[::-1] if sm % 2 else flags
            rm = row(sm, pm, im, am, "reference")
            for leg in (0, 1):
                loaded = pm == "ss" and im >= meta["settle_samples"] and e[leg] > meta["touchdown_load"]
                if (k == 0 or m >= 1) and flags[leg] and (k == 0 or loaded):
                    pitch_sum[leg] += y[legs[leg]].sum() - rm[legs[leg]].sum()
                    pitch_count[leg] += 1
            if m >= 1 and geometry is not None:
                if (pm == "ds" and meta["settle_samples"] <= im < planned["ds"]
                        and min(e[0], e[1]) > meta["touchdown_load"]):
                    closure_z += closure(y)[0] - closure(rm)[0]
                    closure_y = closure_y + y
                    closure_n += 1
                elif pm == "ss" and closure_n:
                    closure_rows.append((closure(closure_y / closure_n)[1], closure_z / closure_n))
                    closure_z, closure_y, closure_n = 0.0, np.zeros(18), 0
            rows = [(np.repeat(np.eye(2)[leg], 3), pitch_sum[leg] / pitch_count[leg], meta["sole_pitch_noise"])
                    for leg in (0, 1) if pitch_count[leg]]
            rows += [(g, z, meta["closure_noise"]) for g, z in closure_rows]
            information = np.eye(6) / prior ** 2 + sum(np.outer(h, h) / n ** 2 for h, _, n in rows)
            estimate = np.linalg.solve(information, sum(h * z / n ** 2 for h, z, n in rows) + np.zeros(6))
            y = y.copy()
            y[3:9] -= estimate
        if meta["predicts"] and delay > 0:
            d = y - row(*used[m][:3], used[m][3], "reference")
            for j in range(m, k):
                sj, pj, ij, aj = used[j]
                d = (row(sj, pj, ij, aj, "a") @ d
                     + row(sj, pj, ij, aj, "b") @ (sent[j] - row(sj, pj, ij, aj, "u_nominal")))
            estimate = r + d
        else:
            estimate = y
        u = np.clip(row(s, p, i, a, "feedforward") + row(s, p, i, a, "gain") @ (r - estimate), -limit, limit)
        sent.append(u)
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        signals.append(_events(model, data, soles, toes, points))
        k += 1
    return np.array(trajectory)


@pytest.mark.parametrize("delay", [0.001, 0.003])
def test_a_loop_written_from_the_document_reproduces_the_replay(walkable_gait1, tmp_path, delay):
    options = ReplayOptions(steps=STEPS, delay=delay)
    trace = replay(walkable_gait1, options)
    path = save_controller(tmp_path / "controller.npz", controller_for(walkable_gait1, options),
                           delay=delay, limits=walkable_gait1.torque_limits(), weight=trace.weight)
    model = motor_model(replay_model())
    qpos = run_file(path, model, trace.qpos[0], trace.qvel[0])
    assert qpos.shape == trace.qpos.shape
    assert np.max(np.abs(qpos - trace.qpos)) < AGREEMENT


def test_the_file_holds_the_tables_as_they_were(walkable_gait1, tmp_path):
    tables = controller_for(walkable_gait1, ReplayOptions())
    path = save_controller(tmp_path / "c.npz", tables, delay=0.001,
                           limits=walkable_gait1.torque_limits(), weight=439.49)
    meta, loaded = load_controller(path)
    assert meta["schema"] == "biped-controller/1" and meta["delay_samples"] == 1
    for phase in ("ds", "ss"):
        for key in ("reference", "feedforward", "gain", "a", "b", "u_nominal", "flat"):
            assert np.array_equal(getattr(getattr(loaded, phase), key), getattr(getattr(tables, phase), key))
    assert loaded.touchdown_load == tables.touchdown_load and loaded.gait == tables.gait


def test_a_file_of_another_kind_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, meta=np.frombuffer(json.dumps({"schema": "other"}).encode(), dtype=np.uint8))
    with pytest.raises(ValueError, match="is not a biped-controller/1 file"):
        load_controller(path)
