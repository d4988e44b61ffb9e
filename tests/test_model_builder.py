"""design.model_builder: the committed model is what the builder writes from Table I.

The builder needs dm_control, the optional ``model`` extra (``make model``, ``make check-model``);
without it these tests are skipped. The committed model's physics is still held to Table I
without dm_control: test_mujoco_crosscheck compares its mass matrix, bias forces, contact points
and centre of mass with the analytic model's, and test_model_file its limits and friction.
"""

import subprocess
import sys

import pytest

pytest.importorskip("dm_control", reason="the model builder needs the optional extra: pip install -e '.[model]'")

from design.model_builder import MODEL_PATH, model_xml  # noqa: E402


def test_committed_model_is_not_stale():
    assert MODEL_PATH.read_text() == model_xml(), "models/biped_planar.xml is stale: run `make model`"


def test_model_builder_check_detects_a_stale_file(tmp_path):
    stale = tmp_path / "model.xml"
    stale.write_text(MODEL_PATH.read_text().replace('mass="29"', 'mass="30"'))
    result = subprocess.run([sys.executable, "-m", "design.model_builder", "--check", "--out", str(stale)],
                            capture_output=True, text=True)
    assert result.returncode == 1 and "is stale" in result.stderr
    fresh = subprocess.run([sys.executable, "-m", "design.model_builder", "--check"],
                           capture_output=True, text=True)
    assert fresh.returncode == 0, fresh.stderr
