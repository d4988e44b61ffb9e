"""Atomic writes (gaitspec.atomic): a target is the old file or the new one, never a part."""

import json
import os

import pytest

from gaitspec.atomic import atomic_path, write_json_atomic, write_text_atomic


def test_a_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "report.json"
    write_text_atomic(target, "old\n")
    write_json_atomic(target, {"a": 1})
    assert json.loads(target.read_text()) == {"a": 1}
    assert os.listdir(target.parent) == ["report.json"]
    assert oct(target.stat().st_mode & 0o777) == oct(0o644)


def test_a_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "figure.png"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".png" and tmp != target
        tmp.write_text("half")
        raise RuntimeError("interrupted mid-write")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["figure.png"]


def test_gait_files_and_figures_are_written_through_it(tmp_path, monkeypatch):
    """The optimiser's writers go through atomic_path: a failing rename leaves no file."""
    import gaitspec.atomic as atomic
    from optimise.feasibility import write_feasibility
    from optimise.report import plot_cost_vs_speed

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", failing_replace)
    doc = {"schema": "biped-feasibility/1", "gaits": {}}
    with pytest.raises(OSError):
        write_feasibility(tmp_path / "f.json", doc)
    with pytest.raises(OSError):
        plot_cost_vs_speed(doc, tmp_path / "f.png")
    assert os.listdir(tmp_path) == []
