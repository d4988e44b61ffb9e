"""``validate --gait G --speed V ...``: bad input is one pinned line and exit 2; a replay prints
the table, writes the report and exits 0/1 with the verdict; at a speed of the committed range
the designed gait is replayed and judged as the range judged it; elsewhere the cached gait is
used, or the optimiser is run (as a subprocess) and its gait cached."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gaitspec.atomic import read_json
from validate import cli, gait_source
from validate.gait_source import (
    cache_is_current,
    cache_path,
    digest_path,
    optimiser_command,
    optimiser_digest,
    resolve_gait,
    write_cache_digest,
)
from validate.model_errors import ERROR_FAMILIES
from validate.variants import mark_infeasible


@pytest.fixture(scope="module")
def gait1_file(tmp_path_factory, gait1_path):
    """A private copy of the shared gait-1 file (the tests below move it around)."""
    copy = tmp_path_factory.mktemp("gait") / "gait1_v0.500.json"
    copy.write_text(json.dumps(read_json(gait1_path)))
    return copy


def _main(capsys, *args):
    """cli.main in-process: (exit status, stdout, stderr lines)."""
    try:
        code = cli.main(list(args))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def _bad(capsys, message, *args):
    code, _, err = _main(capsys, *args)
    assert code == 2 and err == [message], err


def test_usage_errors(capsys, tmp_path, monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    _bad(capsys, "validate: error: argument --gait: invalid choice: 3 (choose from 1, 2) (see --help)",
         "--gait", "3", "--speed", "0.5")
    _bad(capsys, "validate: error: argument --speed: speed must be a positive number of m/s, got "
         "'-0.5' (see --help)", "--gait", "1", "--speed=-0.5")
    _bad(capsys, "validate: error: argument --speed: speed must be a number of m/s, got 'fast' "
         "(see --help)", "--gait", "1", "--speed", "fast")
    _bad(capsys, "validate: error: argument --steps: steps must be between 1 and 200, got 0 "
         "(see --help)", "--gait", "1", "--speed", "0.5", "--steps", "0")
    _bad(capsys, "validate: error: give --gait and --speed (or --gait-file FILE)", "--gait", "1")
    _bad(capsys, "validate: error: --by-family replays the robustness ensemble by family: give "
         "--ensemble N", "--gait-file", str(gait1_file), "--by-family")
    _bad(capsys, "validate: error: argument --delay: delay must be a whole number of 1 ms samples, "
         "got 1.5 ms (see --help)", "--gait", "1", "--speed", "0.5", "--delay", "1.5")
    _bad(capsys, "validate: error: argument --delay: delay must be non-negative, got '-1' (see "
         "--help)", "--gait", "1", "--speed", "0.5", "--delay=-1")


def test_the_optimiser_command_carries_a_warm_start(tmp_path):
    cmd = optimiser_command(1, 0.55, tmp_path / "g.json", warm_start=tmp_path / "n.json")
    assert cmd[-2:] == ["--warm-start", str(tmp_path / "n.json")]
    assert "--warm-start" not in optimiser_command(1, 0.55, tmp_path / "g.json")


def test_profile_chooses_the_optimiser_run_and_its_cache(capsys, tmp_path, monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    # The default profile is the walkable one; the paper's has no suffix.
    assert cache_path(1, 0.5, cache_dir=tmp_path).name == "gait1_v0.500_walkable.json"
    assert cache_path(1, 0.5, profile="paper", cache_dir=tmp_path).name == "gait1_v0.500.json"
    cmd = optimiser_command(2, 0.8, tmp_path / "g.json", profile="paper")
    assert cmd[-6:] == ["--speed", "0.800", "--profile", "paper", "--out", str(tmp_path / "g.json")]
    # A paper-profile cache entry is used for --profile paper, and never for the walkable one.
    cache = tmp_path / "cache"
    cache.mkdir()
    shutil.copy(gait1_file, cache / "gait1_v0.500.json")
    write_cache_digest(cache / "gait1_v0.500.json")
    source = resolve_gait(gait=1, speed=0.5, gait_file=None, profile="paper", cache_dir=cache,
                          log=lambda m: None)
    assert source.kind == "cache" and source.path.name == "gait1_v0.500.json"
    assert not cache_path(1, 0.5, cache_dir=cache).exists()
    _bad(capsys, "validate: error: --profile chooses how the optimiser makes the gait; it cannot be "
         "combined with --gait-file", "--gait-file", str(gait1_file), "--profile", "paper")
    # argparse quotes the choices differently across Python versions: pin the start of the line.
    code, _, err = _main(capsys, "--gait", "1", "--speed", "0.5", "--profile", "safe")
    assert code == 2 and len(err) == 1
    assert err[0].startswith("validate: error: argument --profile: invalid choice: 'safe'")


def test_bad_gait_files(capsys, tmp_path, monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    missing = tmp_path / "none.json"
    _bad(capsys, f"validate: error: gait file not found: {missing}", "--gait-file", str(missing))
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text('{"schema": "biped-gait/1", ')
    _bad(capsys, f"validate: error: gait file {corrupt} is not valid JSON: Expecting property name "
         "enclosed in double quotes at line 1 column 28", "--gait-file", str(corrupt))
    doc = json.loads(gait1_file.read_text())
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(dict(doc, schema="biped-gait/0")))
    _bad(capsys, f"validate: error: gait file {wrong}: schema is 'biped-gait/0', expected "
         "'biped-gait/1'", "--gait-file", str(wrong))
    infeasible = tmp_path / "infeasible.json"
    infeasible.write_text(json.dumps(mark_infeasible(doc)))
    _bad(capsys, f'validate: error: gait file {infeasible} is marked infeasible ("feasible": false): '
         "the optimiser found no gait meeting every constraint", "--gait-file", str(infeasible))
    _bad(capsys, f"validate: error: --gait 2 does not match gait file {gait1_file} (gait 1)",
         "--gait", "2", "--gait-file", str(gait1_file))
    _bad(capsys, f"validate: error: --speed 0.8 does not match gait file {gait1_file} (speed 0.5 m/s)",
         "--gait", "1", "--speed", "0.8", "--gait-file", str(gait1_file))
    assert not (tmp_path / "reports").exists()  # bad input writes nothing


def test_bad_input_in_a_subprocess_is_one_line_without_traceback(tmp_path):
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text("[1, 2")
    result = subprocess.run([sys.executable, "-m", "validate.cli", "--gait-file", str(corrupt)],
                            capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"validate: error: gait file {corrupt} is not valid JSON: Expecting ',' delimiter at line 1 "
        "column 6"]


def test_replay_prints_the_table_and_writes_the_report(capsys, tmp_path, monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    code, out, _ = _main(capsys, "--gait-file", str(gait1_file), "--steps", "2")
    report = tmp_path / "reports" / "validation" / "gait1_v0.50.json"
    doc = json.loads(report.read_text())
    assert code == (0 if doc["verdict"] == "pass" else 1)
    assert doc["steps"] == 2 and len(doc["events"]) == 2 and doc["gait_file"] == str(gait1_file)
    for check in doc["checks"]:
        assert check["status"] in ("pass", "fail")
        assert f"{check['name']}" in out
    header = next(line for line in out.splitlines() if line.startswith("check"))
    assert header.split() == ["check", "measured", "planned", "tolerance", "result"]
    assert f"verdict: {doc['verdict'].upper()}" in out
    assert re.search(r"^encoder offsets read from the flat soles \(each leg's sum\): "
                     r"leg 1 [+-]\d+\.\d\d mrad, leg 2 [+-]\d+\.\d\d mrad$", out, re.MULTILINE)
    assert re.search(r"^encoder offsets corrected \(soles and double-support closures\), mrad: "
                     + ", ".join(rf"{j} [+-]\d+\.\d\d" for j in ("hip1", "knee1", "ankle1", "hip2", "knee2", "ankle2"))
                     + "$", out, re.MULTILINE)
    assert f"wrote {Path('reports/validation/gait1_v0.50.json')}" in out


def test_a_designed_gait_replays_on_its_design_clock_unless_told(capsys, tmp_path, monkeypatch,
                                                                 gait1_file):
    monkeypatch.chdir(tmp_path)
    designed = tmp_path / "designed.json"
    doc = json.loads(gait1_file.read_text())
    designed.write_text(json.dumps(dict(doc, design={"verdict": "pass", "clock": "plan"})))
    report = tmp_path / "reports" / "validation" / "gait1_v0.50.json"
    _, out, _ = _main(capsys, "--gait-file", str(designed), "--steps", "1")
    assert "on the plan clock (the gait file's design clock)" in out
    assert "on the event clock: " in out  # the other clock's verdict
    assert json.loads(report.read_text())["controller"]["clock"] == "plan"
    _, out, _ = _main(capsys, "--gait-file", str(designed), "--steps", "1", "--clock", "event")
    assert ", on the event clock\n" in out and "on the plan clock (strict): " in out
    assert json.loads(report.read_text())["controller"]["clock"] == "event"


def test_the_controller_and_the_servo_reach_the_replay_and_its_report(capsys, tmp_path,
                                                                      monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    report = tmp_path / "reports" / "validation" / "gait1_v0.50.json"
    _, out, _ = _main(capsys, "--gait-file", str(gait1_file), "--steps", "1")
    assert "servo at 1 kHz with a 1 ms measurement delay" in out
    assert "time-varying LQR about the nominal" in out
    doc = json.loads(report.read_text())
    assert doc["servo"]["delay"] == 0.001 and doc["controller"]["kind"] == "lqr"
    _, out, _ = _main(capsys, "--gait-file", str(gait1_file), "--steps", "1", "--delay", "3",
                      "--controller", "pd", "--controller-out", str(tmp_path / "c.npz"))
    assert "with a 3 ms measurement delay" in out and "fixed joint PD about the plan" in out
    doc = json.loads(report.read_text())
    assert doc["servo"]["delay"] == 0.003 and doc["controller"]["kind"] == "pd"
    assert f"wrote the controller to {tmp_path / 'c.npz'}" in out and (tmp_path / "c.npz").is_file()


def test_a_speed_of_the_range_replays_its_designed_gait_as_the_range_judged_it(
        capsys, tmp_path, monkeypatch, walkable_gait1_path):
    monkeypatch.chdir(tmp_path)
    table = read_json(gait_source.range_table())
    row = table["gaits"]["1"]["speeds"]["0.50"]
    code, out, _ = _main(capsys, "--gait", "1", "--speed", "0.5")
    assert f"using the designed gait of the validated range, {walkable_gait1_path}" in out
    assert f"replay: {table['steps']} steps" in out
    recorded = "VALIDATED" if row["validated"] else "NOT VALIDATED"
    assert f"the validated range records for this gait: {recorded}" in out
    assert "this run judged it alike and agrees" in out
    assert code == (0 if row["validated"] else 1)
    # --ensemble 0 judges the nominal robot alone (make demo), and says it did not judge alike.
    code, out, _ = _main(capsys, "--gait", "1", "--speed", "0.5", "--ensemble", "0", "--steps", "2")
    assert "judged it alike" not in out and "robustness:" not in out


def test_by_family_prints_one_line_per_family_and_reports_it(capsys, tmp_path, monkeypatch,
                                                            gait1_file):
    monkeypatch.chdir(tmp_path)
    _, out, _ = _main(capsys, "--gait-file", str(gait1_file), "--steps", "1", "--ensemble", "2",
                      "--by-family")
    lines = out.splitlines()
    head = lines.index("ensemble by model-error family (the same 2 robots, one family's errors "
                       "at a time):")
    # The family lines, then the verdict and the report's.
    for line, family in zip(lines[head + 1:], ERROR_FAMILIES, strict=False):
        assert line.split("  ")[1].strip() == family and line.endswith("pass every check")
    doc = json.loads((tmp_path / "reports" / "validation" / "gait1_v0.50.json").read_text())
    rows = doc["ensemble"]["by_family"]
    assert [r["family"] for r in rows] == list(ERROR_FAMILIES)
    assert all(0 <= r["pass_fraction"] <= r["stay_up_fraction"] <= 1 for r in rows)


def test_cached_gait_is_used(capsys, tmp_path, monkeypatch, gait1_file):
    monkeypatch.chdir(tmp_path)
    cache = tmp_path / ".cache" / "gaits"
    cache.mkdir(parents=True)
    shutil.copy(gait1_file, cache / "gait1_v0.500.json")
    write_cache_digest(cache / "gait1_v0.500.json")
    code, out, err = _main(capsys, "--gait", "1", "--speed", "0.5", "--steps", "1", "--profile",
                           "paper")
    assert code in (0, 1), err
    assert f"using the cached optimised gait {Path('.cache/gaits/gait1_v0.500.json')}" in out
    assert "running the optimiser" not in out


@pytest.mark.parametrize("marker", [None, "0123456789abcdef"], ids=["no digest", "other digest"])
def test_a_gait_cached_by_another_optimiser_is_optimised_again(tmp_path, monkeypatch, gait1_file,
                                                                marker):
    cache = tmp_path / "cache"
    cache.mkdir()
    stale = cache / "gait1_v0.500.json"
    stale.write_text(gait1_file.read_text())
    if marker is not None:
        digest_path(stale).write_text(marker + "\n")
    runs = []

    def fake_optimiser(gait, speed, out, *, profile="paper", margins=None, torque_limits=None,
                       log=None):
        runs.append((gait, speed, profile, out.exists()))
        shutil.copy(gait1_file, out)

    monkeypatch.setattr(gait_source, "run_optimiser", fake_optimiser)
    said = []
    source = resolve_gait(gait=1, speed=0.5, gait_file=None, profile="paper", cache_dir=cache,
                          log=said.append)
    # The stale file is removed before the optimiser runs, and the new one is marked current.
    assert runs == [(1, 0.5, "paper", False)] and source.kind == "optimiser"
    assert said[0] == f"the cached gait {stale} was not made by the installed optimiser: optimising again"
    assert cache_is_current(stale) and digest_path(stale).read_text().strip() == optimiser_digest()
    # Next time the cache is used.
    again = resolve_gait(gait=1, speed=0.5, gait_file=None, profile="paper", cache_dir=cache,
                         log=said.append)
    assert again.kind == "cache" and len(runs) == 1


def test_optimiser_digest_follows_source_and_seeds_only(tmp_path):
    pkg = tmp_path / "optimise"
    (pkg / "seeds").mkdir(parents=True)
    (pkg / "__pycache__").mkdir()
    (pkg / "problem.py").write_text("WALKABLE = 1\n")
    (pkg / "seeds" / "gait1.json").write_text("{}\n")
    first = optimiser_digest([pkg])
    assert len(first) == 16 and first == optimiser_digest([pkg])
    (pkg / "__pycache__" / "problem.cpython-311.pyc").write_bytes(b"compiled")
    (pkg / "notes.txt").write_text("not source")
    assert optimiser_digest([pkg]) == first
    (pkg / "seeds" / "gait1.json").write_text("{ }\n")
    second = optimiser_digest([pkg])
    assert second != first
    (pkg / "problem.py").write_text("WALKABLE = 2\n")
    assert optimiser_digest([pkg]) not in (first, second)
    # The installed package is found (located by find_spec).
    assert optimiser_digest() is not None


def test_missing_gait_runs_the_optimiser_and_caches_it(tmp_path):
    """The real optimiser, as a subprocess of the real console script (tens of seconds); --fresh
    optimises where the committed range has a designed gait."""
    result = subprocess.run([sys.executable, "-m", "validate.cli", "--gait", "1", "--speed", "0.5",
                             "--steps", "1", "--fresh"], capture_output=True, text=True, timeout=900,
                            cwd=tmp_path)
    cached = Path(".cache") / "gaits" / "gait1_v0.500_walkable.json"  # the default profile
    assert result.returncode in (0, 1), result.stdout + result.stderr
    assert f"no cached gait at {cached}" in result.stdout
    assert "running the optimiser:" in result.stdout and "--out " + str(cached) in result.stdout
    assert f"cached the optimised gait in {cached}" in result.stdout
    assert json.loads((tmp_path / cached).read_text())["schema"] == "biped-gait/1"
    assert (tmp_path / "reports" / "validation" / "gait1_v0.50_walkable.json").is_file()


@pytest.mark.parametrize("args", [["model"], ["--help"]])
def test_output_piped_into_a_reader_that_stops_ends_quietly(args):
    # As `validate model | head -1` does: the reader closes its end before the output ends.
    import os

    proc = subprocess.Popen([sys.executable, "-m", "validate.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    proc.stdout.close()
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0 and stderr == ""
