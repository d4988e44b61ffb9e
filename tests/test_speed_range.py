"""validate range's bookkeeping (validate.speed_range) and its figure (validate.range_figure),
on made-up documents."""

from validate.range_figure import plot_validated_range
from validate.speed_range import contiguous_range


def _rows(pattern):
    return {f"{v:.2f}": {"validated": ok, "feasible": True} for v, ok in pattern}


def test_contiguous_range_is_the_longest_run():
    rows = _rows(((0.2, True), (0.25, False), (0.3, True), (0.35, True), (0.4, True),
                  (0.45, False), (0.5, True)))
    assert contiguous_range(rows) == [0.3, 0.4]
    assert contiguous_range(rows, "feasible") == [0.2, 0.5]
    assert contiguous_range({"0.20": {"validated": False}}) is None
    # A tie keeps the lower run.
    assert contiguous_range(_rows(((0.2, True), (0.25, False), (0.3, True)))) == [0.2, 0.2]


def test_the_figure_is_drawn_from_a_document(tmp_path):
    doc = {"profile": "walkable", "steps": 10, "gaits": {
        "1": {"speeds": _rows(((0.3, True), (0.35, True), (0.4, False))),
              "validated_range": [0.3, 0.35]},
        "2": {"speeds": _rows(((0.5, False),)), "validated_range": None}}}
    paper = {"gaits": {"1": {"speeds": {"0.30": {"feasible": True}}}}}
    path = plot_validated_range(doc, tmp_path / "range.png", paper=paper)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert not [p for p in tmp_path.iterdir() if "tmp" in p.name]
