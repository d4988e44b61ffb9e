"""validate.gaitfile: a real gait file loads; malformed ones raise one-line GaitFileErrors;
validate.variants makes well-formed failure cases."""

import json
import shutil

import numpy as np
import pytest

from gaitspec.atomic import read_json
from validate.gaitfile import GaitFileError, InfeasibleGaitError, load_gait_file, parse_gait_document
from validate.variants import mark_infeasible, relabel_gait, shift_liftoff


@pytest.fixture(scope="module")
def gait1_doc(gait1_path):
    """The gait-1 0.5 m/s gait file, as a JSON document."""
    return read_json(gait1_path)


def test_real_gait_file_loads(gait1_doc):
    plan = parse_gait_document(gait1_doc)
    assert plan.gait == 1 and plan.feasible
    assert plan.q.shape == (plan.n_samples, 9) and plan.torque.shape == (plan.n_samples, 6)
    assert plan.phase[plan.ds_slice.stop - 1] == "ds" and plan.phase[plan.ss_slice.start] == "ss"
    assert plan.t[plan.ds_slice.stop - 1] == pytest.approx(plan.t_ds)
    assert plan.impacts[-1].kind == "flat"
    np.testing.assert_allclose(plan.torque_limits(), [20, 10, 30, 30, 10, 20])
    assert not plan.q.flags.writeable


def _expect(doc, message):
    with pytest.raises(GaitFileError) as info:
        parse_gait_document(doc, "g.json")
    text = str(info.value)
    assert "\n" not in text and text == f"gait file g.json: {message}", text


def test_schema_errors_are_one_line(gait1_doc):
    _expect([], "the document is not a JSON object")
    _expect(dict(gait1_doc, schema="biped-gait/0"),
            "schema is 'biped-gait/0', expected 'biped-gait/1'")
    _expect({k: v for k, v in gait1_doc.items() if k != "samples"}, "missing keys ['samples']")
    _expect(dict(gait1_doc, gait=3), "'gait' must be 1 or 2, got 3")
    _expect(dict(gait1_doc, step_time=-1.0), "'step_time' must be positive, got -1.0")
    bad = json.loads(json.dumps(gait1_doc))
    bad["samples"]["q"][3] = bad["samples"]["q"][3][:8]
    _expect(bad, "samples.q[3] must be a list of 9 numbers")
    bad["samples"]["q"][3] = ["a"] * 9
    _expect(bad, "samples.q is not numeric")
    bad["samples"]["q"][3] = [float("nan")] * 9
    _expect(bad, "samples.q contains NaN or infinite values")
    bad = json.loads(json.dumps(gait1_doc))
    bad["samples"]["contact1"][0] = "knee"
    _expect(bad, "samples.contact1 has unknown labels ['knee'], allowed ['flat', 'heel', 'toe', 'none']")
    _expect(relabel_gait(gait1_doc, 1) | {"impacts": []}, "gait 1 must have impacts ['flat'], got []")


def test_the_design_entrys_clock_is_the_controllers_clock(gait1_doc):
    assert parse_gait_document(gait1_doc).controller_clock is None
    assert parse_gait_document(dict(gait1_doc, design={"verdict": "pass"})).controller_clock is None
    for clock in ("event", "plan"):
        doc = dict(gait1_doc, design={"verdict": "pass", "clock": clock})
        assert parse_gait_document(doc).controller_clock == clock
    _expect(dict(gait1_doc, design={"clock": "wall"}),
            "design.clock must be one of event, plan, got 'wall'")


def test_file_errors(tmp_path):
    with pytest.raises(GaitFileError, match=r"^gait file not found: .*none\.json$"):
        load_gait_file(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(GaitFileError, match=r"is not valid JSON: Expecting property name"):
        load_gait_file(bad)


def test_infeasible_is_refused_unless_asked(gait1_doc):
    doc = mark_infeasible(gait1_doc)
    with pytest.raises(InfeasibleGaitError, match="marked infeasible"):
        parse_gait_document(doc)
    assert not parse_gait_document(doc, allow_infeasible=True).feasible


def test_shift_liftoff_moves_only_the_boundary(gait1_doc):
    plan = parse_gait_document(gait1_doc)
    shifted = parse_gait_document(shift_liftoff(gait1_doc, 0.03))
    assert shifted.t_ds == pytest.approx(plan.t_ds + 0.03, abs=0.003)
    assert shifted.n_samples == plan.n_samples
    # Same motion: every original time is still there with the same q.
    for t, q in zip(plan.t, plan.q, strict=True):
        i = int(np.argmin(np.abs(shifted.t - t)))
        np.testing.assert_array_equal(shifted.q[i], q)
    assert shifted.contact2[shifted.ds_slice.stop - 1] == "toe"


def test_relabel_gait_is_well_formed(gait1_doc):
    plan = parse_gait_document(relabel_gait(gait1_doc, 2))
    assert plan.gait == 2 and [i.kind for i in plan.impacts] == ["forefoot", "heel"]


def test_shared_copy_is_not_modified(gait1_doc, tmp_path):
    # The variants deep-copy: the fixture stays a valid gait-1 document.
    shift_liftoff(gait1_doc, 0.02)
    relabel_gait(gait1_doc, 2)
    path = tmp_path / "g.json"
    path.write_text(json.dumps(gait1_doc))
    assert load_gait_file(path).gait == 1
    shutil.rmtree(tmp_path)
