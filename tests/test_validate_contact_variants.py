"""Contact variants (``mujoco_model.CONTACT_VARIANTS``) and the contact-sensitivity study: each variant
changes exactly the settings it names, is still a stiff non-slipping contact, cannot turn a
failing plan into a passing one, and its verdicts reach the table and the JSON report."""

import json

import numpy as np
import pytest

from validate import cli
from validate.checks import CheckStatus
from validate.gaitfile import load_gait_file
from validate.model_check import SINK_TOLERANCE, SLIP_TOLERANCE, standing_check
from validate.mujoco_model import CONTACT_VARIANT_NAMES, CONTACT_VARIANTS, replay_model
from validate.pipeline import contact_sensitivity
from validate.replay import ReplayOptions

CONTACT_GEOMS = ("floor", "foot1_sole", "foot2_sole")


def test_each_variant_changes_only_what_it_names():
    base = replay_model()
    assert CONTACT_VARIANT_NAMES[0] == "model"
    for variant in CONTACT_VARIANTS:
        model = replay_model(contact=variant.name)
        for g in range(model.ngeom):
            name = model.geom(g).name
            want = (variant.solimp if variant.solimp is not None and name in CONTACT_GEOMS
                    else base.geom_solimp[g])
            np.testing.assert_array_equal(model.geom_solimp[g], want, err_msg=f"{variant.name} {name}")
            np.testing.assert_array_equal(model.geom_solref[g], base.geom_solref[g])
            np.testing.assert_array_equal(model.geom_friction[g], base.geom_friction[g])
        want_dt = variant.timestep if variant.timestep is not None else base.opt.timestep
        assert model.opt.timestep == want_dt
        assert model.opt.impratio == base.opt.impratio and model.opt.cone == base.opt.cone
    # The variants differ from the model in what they claim to change.
    stiff = replay_model(contact="stiff-onset")
    assert stiff.geom_solimp[stiff.geom("floor").id][0] > base.geom_solimp[base.geom("floor").id][0]
    assert replay_model(contact="half-step").opt.timestep < base.opt.timestep


def test_unknown_variant_is_a_one_line_error():
    with pytest.raises(ValueError, match=r"^contact variant must be one of \('model', "
                                         r"'stiff-onset', 'half-step'\), got 'rubber'$"):
        ReplayOptions(contact="rubber")


@pytest.mark.parametrize("name", CONTACT_VARIANT_NAMES)
def test_every_variant_is_still_a_stiff_non_slipping_contact(name):
    report = standing_check(replay_model(contact=name))
    assert report.status is CheckStatus.PASS, report.messages
    assert report.max_sink <= SINK_TOLERANCE and report.max_sole_slip <= SLIP_TOLERANCE


def test_a_failing_plan_fails_under_every_variant(gait1_path):
    # Zeroed feedforward must fail whatever the contact model: the study cannot pass a bad plan.
    rows = contact_sensitivity(load_gait_file(gait1_path), ReplayOptions(steps=2, feedforward_scale=0.0))
    assert [r.variant for r in rows] == list(CONTACT_VARIANT_NAMES)
    for row in rows:
        assert row.validation.status is CheckStatus.FAIL, row.variant
        assert any(c.name.startswith("no fall") for c in row.validation.failed()), row.variant


def test_sensitivity_table_and_report(capsys, tmp_path, gait1_path):
    report = tmp_path / "r.json"
    code = cli.main(["--gait-file", str(gait1_path), "--steps", "1", "--contact-sensitivity",
                     "--report", str(report)])
    out = capsys.readouterr().out
    assert code in (0, 1)
    lines = out.splitlines()
    start = lines.index("contact sensitivity: the same plan and controller under each contact variant")
    rows = [line.split()[0] for line in lines[start + 3: start + 3 + len(CONTACT_VARIANTS)]]
    assert rows == list(CONTACT_VARIANT_NAMES)
    assert any(line.startswith("depends on the contact variant: ") for line in lines[start:])
    doc = json.loads(report.read_text())
    assert [r["variant"] for r in doc["contact_sensitivity"]] == list(CONTACT_VARIANT_NAMES)
    assert doc["contact_variant"] == "model"
    # The "model" row is the main replay: same verdict and failed checks.
    assert doc["contact_sensitivity"][0]["failed"] == doc["failed"]


def test_unknown_variant_on_the_command_line(capsys):
    assert cli.main(["--gait", "1", "--speed", "0.5", "--contact", "rubber"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "validate: error: argument --contact: invalid choice: 'rubber' (choose from 'model', "
        "'stiff-onset', 'half-step') (see --help)"]
