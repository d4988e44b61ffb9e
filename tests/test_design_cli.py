"""``design``: its commands' bad input is one pinned line and exit 2; ``design range`` writes the
range of another robot beside the committed one; the shared CLI scaffold (gaitspec.cli) ends
every tool the same way."""

from pathlib import Path

import pytest

from design import cli
from gaitspec import cli as scaffold


def _main(capsys, *args):
    try:
        code = cli.main(list(args))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


@pytest.mark.parametrize("args, message", [
    (["fly"], "design: error: give a command: range or speed, got 'fly' (see --help)"),
    ([], "design: error: give a command: range or speed (see --help)"),
    (["range", "--rounds", "11"],
     "design range: error: argument --rounds: rounds must be between 0 and 10, got 11 (see --help)"),
    (["range", "--speeds", "0.3:0.4:0.05", "--anchor", "0.33"],
     "design range: error: the anchor 0.33 m/s is not one of the grid speeds (see --help)"),
    (["speed", "--gait", "1"],
     "design speed: error: the following arguments are required: --speed (see --help)"),
    (["range", "--torque-limit", "knee=1", "--torque-limit", "knee=2"],
     "design: error: the knee torque limit is given twice"),
])
def test_bad_usage_is_one_line_and_exit_2(capsys, monkeypatch, args, message):
    from design import range as design_range

    monkeypatch.setattr(design_range, "run_range", _raise_anchor)
    code, _, err = _main(capsys, *args)
    assert code == 2 and err == [message], err


def _raise_anchor(settings, gaits, speeds, **kwargs):
    design_range_module = __import__("design.range", fromlist=["chain_order"])
    design_range_module.chain_order(speeds, kwargs["anchor"])
    return {"steps": 10, "gaits": {}}


def test_a_range_for_other_torque_limits_writes_beside_the_committed_one(monkeypatch, tmp_path, capsys):
    from design import figure, report
    from design import range as design_range

    seen = {}

    def fake_range(settings, gaits, speeds, **kwargs):
        seen.update(kwargs, settings=settings)
        return {"steps": 10, "gaits": {}}

    monkeypatch.setattr(design_range, "run_range", fake_range)
    monkeypatch.setattr(figure, "plot_from_files", lambda *a: seen.setdefault("figure", a))
    monkeypatch.setattr(report, "write_section", lambda out, **kw: seen.setdefault("section", out))
    monkeypatch.chdir(tmp_path)
    assert _main(capsys, "range", "--gait", "1", "--speeds", "0.8:0.8:0.05", "--workers", "0",
                 "--torque-limit", "knee=12.5")[0] == 0
    assert seen["out"] == Path("reports/validated_range_knee12.5.json")
    assert seen["figure"][1] == Path("reports/figures/validated_range_knee12.5.png")
    # The golden table is of Table IV's robot: no cost ratio against it for another robot.
    assert seen["paper_table"] is None and seen["settings"].torque_limits == (("knee", 12.5),)
    assert seen["settings"].robot.limits.knee_torque == 12.5
    seen.clear()
    assert _main(capsys, "range", "--gait", "1", "--speeds", "0.8:0.8:0.05", "--workers", "0")[0] == 0
    assert seen["out"] == Path("reports/validated_range.json")
    assert seen["paper_table"] == Path("reports/golden_feasibility.json")
    assert seen["settings"].torque_limits == () and seen["settings"].rounds == 5


def test_the_scaffold_ends_each_tool_alike(capsys):
    def bad(argv):
        raise scaffold.BadUsage("no such thing")

    def interrupted(argv):
        raise KeyboardInterrupt

    assert scaffold.run_main("tool", bad, []) == scaffold.EXIT_BAD_INPUT
    assert capsys.readouterr().err.strip() == "tool: error: no such thing"
    assert scaffold.run_main("tool", interrupted, []) == scaffold.EXIT_INTERRUPTED
    assert scaffold.run_main("tool", lambda argv: 0, []) == 0
    parse = scaffold.whole_number("steps", 1, 3)
    with pytest.raises(Exception, match="steps must be a whole number, got 'x'"):
        parse("x")
