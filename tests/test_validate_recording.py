"""The Rerun recording: saved headless, read back with rerun.chunk.RrdReader, it holds the
expected entities over the replay's time range; logging does not change the simulation."""


import numpy as np
import pytest

from validate.pipeline import validate_plan
from validate.replay import ReplayOptions

STEPS = 2


@pytest.fixture(scope="module")
def recorded(gait1, tmp_path_factory):
    rrd = tmp_path_factory.mktemp("rrd") / "replay.rrd"
    outcome = validate_plan(gait1, ReplayOptions(steps=STEPS), rrd=rrd)
    return outcome, rrd


def _chunks(rrd):
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    return reader.stream().to_chunks()


def _times(chunk):
    batch = chunk.to_record_batch()
    return np.array(batch.column("sim_time").cast("int64").to_numpy()) * 1e-9


def test_recording_holds_the_expected_entities_over_the_replay(recorded, gait1):
    outcome, rrd = recorded
    chunks = _chunks(rrd)
    by_entity = {}
    for c in chunks:
        by_entity.setdefault(c.entity_path, []).append(c)
    expected_timed = ["/world/sim/trunk", "/world/sim/foot1", "/world/plan/trunk",
                      "/world/plan/foot2", "/world/sim/contacts", "/world/sim/grf",
                      "/plots/joints/knee1/sim", "/plots/joints/knee1/plan",
                      "/plots/torque/ankle2/sim", "/plots/torque/ankle2/plan",
                      "/plots/grf/foot1/sim", "/events", "/checks"]
    for entity in expected_timed:
        timed = [c for c in by_entity.get(entity, []) if not c.is_static]
        assert timed, f"{entity} missing"
        assert all("sim_time" in c.timeline_names for c in timed)
    for entity in ("/world/sim/trunk/capsules", "/world/sim/foot1/boxes", "/world/floor"):
        assert all(c.is_static for c in by_entity[entity]), entity
    t_end = outcome.trace.t[-1]
    series = np.concatenate([_times(c) for c in by_entity["/plots/joints/knee1/sim"] if not c.is_static])
    assert series.size == outcome.trace.t.size
    assert series.min() == pytest.approx(0.0, abs=1e-9) and series.max() == pytest.approx(t_end, abs=1e-6)
    poses = np.concatenate([_times(c) for c in by_entity["/world/sim/trunk"] if not c.is_static])
    assert poses.min() == pytest.approx(0.0, abs=1e-9) and poses.max() > t_end - 0.01
    events = sum(c.num_rows for c in by_entity["/events"])
    assert events >= 2 * STEPS  # at least the planned phases of every step
    checks = sum(c.num_rows for c in by_entity["/checks"])
    assert checks == len(outcome.validation.checks)


def test_recording_does_not_change_the_simulation(recorded, gait1):
    outcome, _ = recorded
    plain = validate_plan(gait1, ReplayOptions(steps=STEPS))
    assert np.array_equal(plain.trace.qpos, outcome.trace.qpos)
    assert [c.measured for c in plain.validation.checks] == [c.measured for c in outcome.validation.checks]
