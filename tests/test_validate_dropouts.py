"""Contact dropouts (``events.ContactDropout``): a loaded sole whose ground force vanishes for a
few milliseconds and returns. Detected on made-up force records whose answer is known, and on a
real replay checked sample by sample with a plain loop (not the detector's run arithmetic)."""

import json

import numpy as np
import pytest

from validate import cli
from validate.checks import DROPOUT_AFTERMATH, dropout_before, validate_trace
from validate.events import DROPOUT_LOAD_FRACTION, DROPOUT_MAX_TIME, LOAD_FRACTION, ContactDropout, dropouts_from_normal
from validate.replay import ReplayOptions, replay

DT = 0.001
THRESHOLD, DROP_LOAD, MAX_SAMPLES = 4.4, 44.0, 5


def _detect(normal, step=None):
    normal = np.asarray(normal, dtype=float)
    step = np.zeros(normal.shape[0], dtype=int) if step is None else step
    return dropouts_from_normal(normal, timestep=DT, load_threshold=THRESHOLD,
                                dropout_load=DROP_LOAD, max_samples=MAX_SAMPLES, step=step)


def _record(*segments):
    """Foot 1's normal force from (value, samples) segments; foot 2 carries 200 N throughout."""
    f1 = np.concatenate([np.full(n, v, dtype=float) for v, n in segments])
    return np.stack([f1, np.full(f1.size, 200.0)], axis=1)


def test_a_short_unload_after_load_is_a_dropout():
    drops = _detect(_record((300.0, 10), (0.0, 1), (250.0, 10)))
    assert drops == (ContactDropout(foot=1, step=0, start=0.010, duration=0.001, load_before=300.0),)


def test_the_longest_dropout_lasts_max_samples():
    assert len(_detect(_record((300.0, 10), (0.0, MAX_SAMPLES), (250.0, 10)))) == 1
    assert _detect(_record((300.0, 10), (0.0, MAX_SAMPLES + 1), (250.0, 10))) == ()


def test_a_liftoff_is_not_a_dropout():
    # The rear foot unloads and stays unloaded: a liftoff, however loaded it was before.
    assert _detect(_record((300.0, 10), (0.0, 200), (250.0, 10))) == ()
    # Unloaded until the end of the record: no return, no dropout.
    assert _detect(_record((300.0, 10), (0.0, 2))) == ()


def test_a_lightly_loaded_sole_that_unloads_is_not_a_dropout():
    # 20 N before (a grazing landing, a rear toe about to leave): below DROP_LOAD.
    assert _detect(_record((20.0, 10), (0.0, 1), (250.0, 10))) == ()
    # A force at the loaded threshold itself counts as unloaded, so 4.4 N does not end a run.
    assert _detect(_record((300.0, 10), (0.0, 1), (THRESHOLD, 1), (0.0, 1), (250.0, 10)))[0].duration \
        == pytest.approx(0.003)


def test_a_run_at_the_start_is_not_a_dropout():
    assert _detect(_record((0.0, 2), (300.0, 10))) == ()


def test_feet_steps_and_order():
    normal = _record((300.0, 10), (0.0, 2), (250.0, 20))
    normal[5, 1] = 0.0  # foot 2 drops out earlier, for one sample
    step = np.repeat([0, 1], [8, normal.shape[0] - 8])
    drops = _detect(normal, step)
    assert [(d.foot, d.step, d.start, d.duration) for d in drops] == [(2, 0, 0.005, 0.001),
                                                                     (1, 1, 0.010, 0.002)]


def test_dropout_before_looks_back_at_most_the_aftermath():
    d = ContactDropout(foot=1, step=0, start=0.100, duration=0.001, load_before=300.0)
    assert dropout_before((d,), 0.100 + DROPOUT_AFTERMATH) is d
    assert dropout_before((d,), 0.100 + DROPOUT_AFTERMATH + 0.001) is None
    assert dropout_before((d,), 0.099) is None


def _by_loop(normal, weight, dt):
    """The definition, sample by sample: (foot, first unloaded index, unloaded samples)."""
    light, heavy = LOAD_FRACTION * weight, DROPOUT_LOAD_FRACTION * weight
    longest = int(round(DROPOUT_MAX_TIME / dt))
    found = []
    for f in range(2):
        i = 1
        while i < len(normal):
            if normal[i, f] <= light < normal[i - 1, f]:
                j = i
                while j < len(normal) and normal[j, f] <= light:
                    j += 1
                if j < len(normal) and j - i <= longest and normal[i - 1, f] >= heavy:
                    found.append((f + 1, i, j - i))
                i = j
            else:
                i += 1
    return sorted(found, key=lambda x: (x[1], x[0]))


def test_dropouts_of_a_replay_match_the_definition(gait1):
    trace = replay(gait1, ReplayOptions(steps=3))
    validation = validate_trace(gait1, trace)
    normal = trace.foot_force[..., 2]
    expected = _by_loop(normal, trace.weight, trace.timestep)
    got = [(d.foot, int(round(d.start / trace.timestep)), int(round(d.duration / trace.timestep)))
           for d in validation.dropouts]
    assert got == expected
    for d in validation.dropouts:
        i = int(round(d.start / trace.timestep))
        assert d.load_before == normal[i - 1, d.foot - 1]
        assert d.step == int(trace.ref.step[i])


def test_report_and_summary_list_the_dropouts(capsys, tmp_path, gait1):
    out = tmp_path / "report.json"
    code = cli.main(["--gait-file", str(gait1.path), "--steps", "3", "--report", str(out)])
    assert code in (0, 1)
    lines = capsys.readouterr().out.splitlines()
    doc = json.loads(out.read_text())
    summary = [ln for ln in lines if ln.startswith("contact dropouts (a sole carrying >= 10% of the "
                                                   "weight lost its ground force for <= 5 ms")]
    assert len(summary) == 1
    assert summary[0].split(": the soft contact's events, not the plan's): ")[1].split(":")[0] \
        == str(len(doc["contact_dropouts"]))
    for d in doc["contact_dropouts"]:
        assert set(d) == {"foot", "step", "start", "duration", "load_before"}
