"""The console scripts: help, exit statuses, one-line errors."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def run(*args):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("module", ["optimise.cli", "validate.cli"])
def test_help_exits_zero(module):
    result = run(module, "--help")
    assert result.returncode == 0 and "usage:" in result.stdout


@pytest.mark.parametrize("module,args,expected", [
    ("optimise.cli", [], "optimise: error: the following arguments are required: COMMAND (see --help)"),
    ("optimise.cli", ["fly"], "optimise: error: argument COMMAND: invalid choice: 'fly'"),
    ("validate.cli", [], "validate: error: the following arguments are required: COMMAND (see --help)"),
    ("validate.cli", ["model", "--bogus"], "validate: error: unrecognized arguments: --bogus"),
])
def test_bad_usage_is_one_line_and_exit_2(module, args, expected):
    result = run(module, *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected), result.stderr


def test_validate_model_missing_file_is_one_line_exit_2(tmp_path):
    result = run("validate.cli", "model", "--model", str(tmp_path / "none.xml"))
    assert result.returncode == 2
    assert result.stderr.strip() == f"validate: error: model file not found: {tmp_path / 'none.xml'}"


def test_validate_model_stands():
    result = run("validate.cli", "model")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "total mass 44.800 kg" in result.stdout and result.stdout.strip().endswith("verdict: PASS")


def test_optimise_robot_reports_the_model():
    result = run("optimise.cli", "robot")
    assert result.returncode == 0
    assert "total mass 44.800 kg" in result.stdout


def test_console_scripts_are_installed():
    for script in ("optimise", "validate"):
        assert shutil.which(script, path=str(Path(sys.executable).parent)), script


def test_optimise_does_not_import_mujoco_or_validate():
    """The optimiser's layering: no module of it pulls in MuJoCo, Rerun, dm_control or validate."""
    code = ("import importlib, pkgutil, sys, optimise; "
            "[importlib.import_module('optimise.' + m.name) for m in pkgutil.iter_modules(optimise.__path__)]; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('mujoco', 'rerun', 'validate', 'dm_control')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
