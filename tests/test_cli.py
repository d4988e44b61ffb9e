"""The console scripts: help, exit statuses, one-line errors."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# Guards against a hung command only (a solve or a replay takes seconds; a loaded machine many
# times longer), never a measure of speed.
HANG_TIMEOUT_S = 900


def run(*args):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                          timeout=HANG_TIMEOUT_S)


@pytest.mark.parametrize("module", ["optimise.cli", "validate.cli"])
def test_help_exits_zero(module):
    result = run(module, "--help")
    assert result.returncode == 0 and "usage:" in result.stdout


@pytest.mark.parametrize("module,args,expected", [
    ("optimise.cli", [], "optimise: error: the following arguments are required: --gait, --speed"),
    ("optimise.cli", ["--gait", "3", "--speed", "0.5"], "optimise: error: argument --gait: invalid choice: 3"),
    ("optimise.cli", ["--gait", "1", "--speed", "0"],
     "optimise: error: argument --speed: speed must be a positive number of m/s, got '0'"),
    ("optimise.cli", ["--gait", "1", "--speed", "-0.3"],
     "optimise: error: argument --speed: speed must be a positive number of m/s, got '-0.3'"),
    ("optimise.cli", ["--gait", "1", "--speed", "nan"],
     "optimise: error: argument --speed: speed must be a positive number of m/s, got 'nan'"),
    ("optimise.cli", ["--gait", "1", "--speed", "fast"],
     "optimise: error: argument --speed: speed must be a number of m/s, got 'fast'"),
    ("optimise.cli", ["--gait", "1", "--speed", "0.5", "--knots", "5"],
     "optimise: error: argument --knots: knots must be two whole numbers SS,DS (single, double "
     "support), got '5'"),
    ("optimise.cli", ["--gait", "1", "--speed", "0.5", "--knots", "1,3"],
     "optimise: error: argument --knots: knots must be 2-12 per phase (both ends included), got '1,3'"),
    ("optimise.cli", ["--gait", "1", "--speed", "0.5", "--knots", "6,13"],
     "optimise: error: argument --knots: knots must be 2-12 per phase (both ends included), got '6,13'"),
    ("optimise.cli", ["sweep", "--speeds", "1.0:0.5:0.1"],
     "optimise sweep: error: argument --speeds: speed range '1.0:0.5:0.1' is reversed (STOP < START)"),
    ("optimise.cli", ["sweep", "--speeds", "0.5:0.6"],
     "optimise sweep: error: argument --speeds: speed range must be START:STOP:STEP, got '0.5:0.6'"),
    ("optimise.cli", ["sweep", "--speeds", "0.5:0.6:0"],
     "optimise sweep: error: argument --speeds: range step must be positive, got '0'"),
    ("optimise.cli", ["sweep", "--gait", "4"], "optimise sweep: error: argument --gait: invalid choice: 4"),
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


def test_optimise_writes_a_feasible_gait_file(tmp_path):
    # The paper profile: the walkable cold solve at this speed ends on one of two optima with the
    # BLAS kernel's rounding (tests/test_rounding.py holds the suite's solves to one answer).
    out = tmp_path / "g1.json"
    result = run("optimise.cli", "--gait", "1", "--speed", "0.5", "--profile", "paper", "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "FEASIBLE" in result.stdout and "T_DS" in result.stdout
    doc = __import__("json").loads(out.read_text())
    assert doc["feasible"] is True and doc["gait"] == 1 and doc["speed"] == 0.5


def test_optimise_infeasible_speed_exits_1_and_names_the_binding_constraints(tmp_path):
    # The two runs (without and with --out) side by side: each is a full multi-start solve.
    command = [sys.executable, "-m", "optimise.cli", "--gait", "2", "--speed", "1.2"]
    out = tmp_path / "infeasible.json"
    plain_dir = tmp_path / "plain"
    plain_dir.mkdir()
    runs = [subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=cwd)
            for args, cwd in ((command, plain_dir), (command + ["--out", str(out)], tmp_path))]
    (stdout, stderr), (_, _) = (p.communicate(timeout=HANG_TIMEOUT_S) for p in runs)
    assert runs[0].returncode == 1, stdout + stderr
    assert stderr.startswith("optimise: no feasible converged gait 2 at 1.2 m/s")
    assert "binding" in stderr and "torque" in stderr
    assert not list(plain_dir.glob("*.json"))  # no file without --out
    assert runs[1].returncode == 1
    assert __import__("json").loads(out.read_text())["feasible"] is False


@pytest.mark.parametrize("buffered", [False, True])
def test_output_piped_into_a_reader_that_stops_ends_quietly(buffered):
    # As `optimise robot | head -1` does: the reader closes its end before the output ends.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if not buffered:
        env["PYTHONUNBUFFERED"] = "1"
    proc = subprocess.Popen([sys.executable, "-m", "optimise.cli", "robot"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    proc.stdout.close()
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=HANG_TIMEOUT_S) == 0 and stderr == ""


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


def test_the_sweep_writes_the_feasibility_map_and_the_table_writes_the_golden_one():
    # The documented paths of `optimise sweep`; the golden table of `make golden` is a separate
    # file that no sweep overwrites.
    from optimise.cli import build_parser
    sweep_args = build_parser().parse_args(["sweep"])
    table_args = build_parser().parse_args(["table"])
    assert sweep_args.out == Path("reports/feasibility.json")
    assert sweep_args.figure == Path("reports/figures/cost_vs_speed.png")
    assert table_args.out == Path("reports/golden_feasibility.json")


def test_every_option_the_help_names_is_accepted():
    """The module docstring (the command's manual) names only options its parsers take."""
    import re

    import optimise.cli as cli
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for line in cli.__doc__.splitlines():
        match = re.match(r"``optimise (\w+)?", line)
        if not match:
            continue
        command = match.group(1) if match.group(1) in cli.SUBCOMMANDS else "solve"
        accepted = set(sub.choices[command]._option_string_actions)
        for option in re.findall(r"--[a-z][a-z-]*", line):
            assert option in accepted, (command, option)


@pytest.mark.parametrize("args", [["sweep", "--help"], ["study", "--help"], ["solve", "--help"],
                                  ["envelope", "--help"]])
def test_subcommand_help_exits_zero(args):
    result = run("optimise.cli", *args)
    assert result.returncode == 0 and result.stdout.startswith(f"usage: optimise {args[0]}")


@pytest.mark.parametrize("args,expected", [
    (["study"], "optimise study: error: the following arguments are required: --param"),
    (["study", "--param", "knee_torque=5:30:5", "--param", "knee_torque=1,2"],
     "optimise study: error: a parameter is given twice"),
    (["study", "--param", "friction=-1,0.5"],
     "optimise study: error: robot parameter friction must be non-negative"),
    (["sweep", "--workers", "0"], "optimise sweep: error: --workers must be at least 1"),
    (["envelope", "--workers", "0"], "optimise envelope: error: --workers must be at least 1"),
    (["envelope", "--profile", "walkable"], "optimise: error: unrecognized arguments: --profile"),
    (["sweep", "--serial", "--workers", "2"],
     "optimise sweep: error: argument --workers: not allowed with argument --serial"),
])
def test_bad_batch_options_are_one_line_and_exit_2(args, expected, tmp_path):
    result = subprocess.run([sys.executable, "-m", "optimise.cli", *args], capture_output=True,
                            text=True, timeout=HANG_TIMEOUT_S, cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected), result.stderr


def test_optimise_warm_starts_from_a_gait_file(gait1_path, tmp_path):
    # The paper's optimum at 0.5 m/s (gzip-compressed, as the designed gait files are).
    out = tmp_path / "g1.json"
    result = run("optimise.cli", "solve", "--gait", "1", "--speed", "0.52", "--profile", "paper",
                 "--warm-start", str(gait1_path), "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "FEASIBLE (from warm from 0.50 m/s" in result.stdout
    assert __import__("json").loads(out.read_text())["speed"] == 0.52


def test_optimise_solves_on_other_knots_from_a_gait_file_on_the_papers(gait1_path, tmp_path):
    import json

    out = tmp_path / "g1.json"
    result = run("optimise.cli", "solve", "--gait", "1", "--speed", "0.52", "--knots", "6,3",
                 "--profile", "paper", "--warm-start", str(gait1_path), "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "FEASIBLE (from warm from 0.50 m/s" in result.stdout
    solver = json.loads(out.read_text())["solver"]
    # 4 DS coordinates at 3 knots and 6 SS coordinates at 6: 4 * 3 + 6 * 6 - 1 entries
    assert (solver["n_ss"], solver["n_ds"], len(solver["P"])) == (6, 3, 47)


def test_bad_warm_starts_are_one_line_and_exit_2(walkable_gait1_path, tmp_path):
    garbled = tmp_path / "garbled.json"
    garbled.write_text("{")
    cases = [
        (["--gait", "2", "--warm-start", str(walkable_gait1_path)],
         f"optimise: error: --warm-start {walkable_gait1_path} is a gait 1 file, not gait 2"),
        (["--gait", "1", "--warm-start", str(garbled)],
         f"optimise: error: --warm-start {garbled}: not a readable gait file"),
        (["--gait", "1", "--warm-start", str(tmp_path / "none.json")],
         f"optimise: error: --warm-start {tmp_path / 'none.json'}: not a readable gait file"),
    ]
    for args, expected in cases:
        result = run("optimise.cli", "--speed", "0.5", *args)
        assert result.returncode == 2, result.stdout + result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(expected), result.stderr


def test_split_option_overrides_the_profiles_split():
    from types import SimpleNamespace

    from optimise.cli import _problem_options

    walkable = SimpleNamespace(profile="walkable", split=None, margin=None)
    assert _problem_options(walkable).split == "limit_weighted"
    forced = SimpleNamespace(profile="walkable", split="constrained", margin=[("torque_margin", 0.2)])
    options = _problem_options(forced)
    assert options.split == "constrained" and options.torque_margin == 0.2
    assert _problem_options(SimpleNamespace(profile="paper", split=None, margin=None)).split == "closed_form"


def test_derivatives_option_reaches_the_problem_and_rejects_others():
    from optimise.cli import _problem_options, build_parser

    commands = (["solve", "--gait", "1", "--speed", "0.5"], ["sweep"], ["table"],
                ["study", "--param", "friction=0.7"])
    for command in commands:
        default = build_parser().parse_args(command)
        assert _problem_options(default).derivatives == "differences"
        exact = build_parser().parse_args(command + ["--derivatives", "complex_step"])
        assert _problem_options(exact).derivatives == "complex_step"
    result = run("optimise.cli", "solve", "--gait", "1", "--speed", "0.5", "--derivatives", "ad")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "optimise solve: error: argument --derivatives: invalid choice: 'ad'"), result.stderr


def test_optimise_plans_for_other_torque_limits(tmp_path):
    import json

    result = subprocess.run([sys.executable, "-m", "optimise.cli", "--gait", "1", "--speed", "0.5",
                             "--torque-limit", "knee=12.5"], capture_output=True, text=True,
                            timeout=HANG_TIMEOUT_S, cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    written = tmp_path / "gait1_v0.500_knee12.5.json"
    assert f"wrote {written.name}" in result.stdout
    limits = json.loads(written.read_text())["robot"]["limits"]
    assert (limits["knee_torque"], limits["hip_torque"], limits["ankle_torque"]) == (12.5, 30.0, 20.0)


@pytest.mark.parametrize("module, args, expected", [
    ("optimise.cli", ["--torque-limit", "knee=12", "--torque-limit", "knee=11"],
     "optimise: error: the knee torque limit is given twice"),
    ("optimise.cli", ["--torque-limit", "elbow=3"],
     "torque limit joint must be one of hip, knee, ankle, got 'elbow'"),
    ("validate.cli", ["model", "--torque-limit", "knee=12", "--torque-limit", "knee=11"],
     "validate: error: the knee torque limit is given twice"),
    ("validate.cli", ["range", "--torque-limit", "hip=0"],
     "torque limit must be a positive number of N*m, got '0'"),
])
def test_bad_torque_limits_are_one_line_and_exit_2(module, args, expected, tmp_path):
    if module == "optimise.cli":
        args = ["--gait", "1", "--speed", "0.5", "--out", str(tmp_path / "g.json"), *args]
    result = run(module, *args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and expected in result.stderr
    assert not (tmp_path / "g.json").exists()


def test_validate_model_describes_and_checks_the_robot_with_other_torque_limits():
    result = run("validate.cli", "model", "--torque-limit", "knee=12.5")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "actuator knee1  torque limit  12.5 N*m" in result.stdout
    assert "actuator hip1   torque limit  30.0 N*m" in result.stdout
    assert result.stdout.strip().endswith("verdict: PASS")
    # The toe pivots run on the variant too: the pressing leg's knee clamp moves their figures.
    def pivots(out):
        return [line for line in out.splitlines() if line.strip().startswith("toe-pivot")]

    assert len(pivots(result.stdout)) == 3   # one per checked delay
    assert pivots(result.stdout) != pivots(run("validate.cli", "model").stdout)


def test_a_gait_planned_for_other_torque_limits_is_not_replayed_on_this_robot(walkable_gait1_path):
    result = run("validate.cli", "--gait-file", str(walkable_gait1_path), "--torque-limit",
                 "knee=12.5", "--steps", "1")
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.strip() == (
        "validate: error: the gait file was planned for torque limits ankle 20, knee 10, hip 30 "
        "N*m, but the robot replaying it has ankle 20, knee 12.5, hip 30 (give --torque-limit "
        "knee=10 to replay it on the robot it was planned for)")
