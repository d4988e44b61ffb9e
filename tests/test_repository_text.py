"""Every tracked text file speaks to a user of the project, not about how it was built, and points
only inside the repository.

- No words of the development process: numbered development stops, "this stop", "the issue's
  bar", "the brief's" and the like (what was tried and when is in docs/decisions.md, in dated
  entries).
- No path outside the repository: a relative path that climbs out of it, an absolute path into
  a home or work directory, or a Markdown file name that no tracked file has.
"""

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SELF = Path(__file__).resolve().relative_to(ROOT).as_posix()

#: How the project was built (case-insensitive).
PROCESS_WORDS = re.compile(
    r"\bstops?\s+\d+"                                                  # numbered development stops
    r"|\b(?:this|each|every|earlier|previous|next|last)\s+stop\b"
    r"|\bstop's\b"
    r"|\b(?:the|this|that)\s+(?:issue|brief)(?:'s)?\b"
    r"|\bbrief's\b",
    re.IGNORECASE)
#: Relative paths (../x) and absolute paths into machine-specific directories.
RELATIVE_PATH = re.compile(r"(?<![\w/.])((?:\.\./)+[\w.\-/]*)")
ABSOLUTE_PATH = re.compile(r"(?<![\w.])/(?:work|home|root|Users|mnt)/")
MARKDOWN_NAME = re.compile(r"(?<![\w/.-])([\w.-]+\.md)\b")
#: The numbered list of errata kept outside the repository (docs/paper.md numbers its own).
OUTSIDE_ERRATA = re.compile(r"\berrata\s+items?\b", re.IGNORECASE)


def _tracked_text_files() -> list[str]:
    names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\0")
    files = []
    for name in filter(None, names):
        path = ROOT / name
        if name == SELF or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue  # binary (figures)
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            continue
        files.append(name)
    return files


FILES = _tracked_text_files()
MARKDOWN_FILES = {Path(f).name for f in FILES if f.endswith(".md")}


def _lines(name: str):
    for number, line in enumerate((ROOT / name).read_text(encoding="utf-8").splitlines(), 1):
        yield number, line


def test_the_scan_sees_the_repository():
    assert "README.md" in FILES and "optimise/solver.py" in FILES and len(FILES) > 50


def test_no_file_speaks_of_how_the_project_was_built():
    found = [f"{name}:{number}: {m.group(0)!r}" for name in FILES for number, line in _lines(name)
             for m in PROCESS_WORDS.finditer(line)]
    assert not found, "words of the development process:\n" + "\n".join(found)


def test_no_file_points_outside_the_repository():
    found = []
    for name in FILES:
        here = (ROOT / name).parent
        for number, line in _lines(name):
            for m in RELATIVE_PATH.finditer(line):
                target = (here / m.group(1)).resolve()
                if not (target.is_relative_to(ROOT) and target.exists()):
                    found.append(f"{name}:{number}: {m.group(1)}")
            for _ in ABSOLUTE_PATH.finditer(line):
                found.append(f"{name}:{number}: {line.strip()[:80]}")
            for m in OUTSIDE_ERRATA.finditer(line):
                found.append(f"{name}:{number}: {m.group(0)} (say: docs/paper.md, erratum N)")
            for m in MARKDOWN_NAME.finditer(line):
                if m.group(1) not in MARKDOWN_FILES:
                    found.append(f"{name}:{number}: {m.group(1)} (no such file in the repository)")
    assert not found, "references outside the repository:\n" + "\n".join(found)


@pytest.mark.parametrize("text, bad", [
    ("as measured at stop 11", True), ("the issue's bar", True), ("earlier this stop", True),
    ("the brief's requirement", True), ("START:STOP:STEP", False), ("both solves stop at FTOL", False),
    ("a full stop (end)", False), ("the constraints that stop the gait", False)])
def test_process_words_pattern(text, bad):
    assert bool(PROCESS_WORDS.search(text)) is bad


def test_path_patterns():
    assert RELATIVE_PATH.search("see ../shared/paper.md").group(1) == "../shared/paper.md"
    assert ABSOLUTE_PATH.search("open /work/shared/x") and not ABSOLUTE_PATH.search("a/work/b")
