"""The reproduction report's comparison of the two double-support splits (optimise.reproduction)."""

from optimise.reproduction import split_comparison


def _table(rows: dict[str, tuple[bool, float]], feasible_range) -> dict:
    speeds = {v: {"feasible": f, "cost": c} for v, (f, c) in rows.items()}
    gait = {"feasible_range": feasible_range, "speeds": speeds}
    return {"gaits": {"1": gait, "2": gait}}


def test_split_comparison_names_speeds_that_differ_and_the_cost_change():
    closed = _table({"0.50": (True, 100.0), "0.55": (True, 200.0), "0.60": (False, 300.0)},
                    [0.5, 0.55])
    constrained = _table({"0.50": (True, 100.0), "0.55": (True, 190.0), "0.60": (True, 280.0)},
                         [0.5, 0.6])
    row = split_comparison(closed, constrained)[2]
    assert row.startswith("| 1 | 0.50–0.55 m/s (2 speeds) | 0.50–0.60 m/s (3 speeds) |")
    assert "0.60 (constrained only)" in row
    assert "equal (within 0.1 %) at 1 of 2 speeds; elsewhere -5.0 % to -5.0 %" in row


def test_split_comparison_of_a_table_with_itself_reports_no_difference():
    table = _table({"0.50": (True, 100.0), "0.60": (False, 300.0)}, [0.5, 0.5])
    row = split_comparison(table, table)[3]
    assert "| none | equal (within 0.1 %) at all 1 |" in row
