"""Which package may import which: validate (the judge) never imports optimise or design at run
time; gaitspec, the shared contract, imports none of them; design, above both, calls them in
this process and starts no optimiser subprocess."""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import validate

#: Run in a child process: any import of an ``optimise`` module raises.
_BLOCK_OPTIMISE = textwrap.dedent("""
    import importlib.abc, sys
    class _Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] in ('optimise', 'design'):
                raise ImportError('validate imported ' + name)
    sys.meta_path.insert(0, _Block())
""")


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCK_OPTIMISE + textwrap.dedent(code), *args],
                          capture_output=True, text=True)


def test_no_validate_module_imports_optimise_or_the_designer():
    result = _run("""
        import importlib, pkgutil, validate
        for m in pkgutil.iter_modules(validate.__path__):
            importlib.import_module('validate.' + m.name)
    """)
    assert result.returncode == 0, result.stderr


def _imported(path: Path) -> set[str]:
    """The top-level packages a module's source imports (absolute imports only)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
        out |= {n.split(".")[0] for n in names}
    return out


def test_no_validate_module_names_optimise_or_the_designer():
    # Read, not imported: an import inside a function counts too.
    for path in Path(validate.__file__).parent.glob("*.py"):
        assert not _imported(path) & {"optimise", "design"}, path.name


def test_optimise_imports_neither_the_judge_nor_the_designer():
    import optimise

    for path in Path(optimise.__file__).parent.glob("*.py"):
        assert not _imported(path) & {"validate", "design", "mujoco", "rerun"}, path.name


def test_the_designer_starts_no_subprocess_to_optimise():
    import design

    for path in Path(design.__file__).parent.glob("*.py"):
        assert not _imported(path) & {"subprocess"}, path.name
        assert "run_optimiser" not in path.read_text(), path.name


def test_a_validation_run_imports_no_optimise_module(gait1_path, tmp_path):
    # The whole command, not only its imports: one step of the main job's gait file, and the
    # model checks.
    result = _run("""
        import sys
        from validate import cli
        code = cli.main(["--gait-file", sys.argv[1], "--steps", "1", "--report", sys.argv[2]])
        sys.exit(0 if code in (0, 1) else code)
    """, str(gait1_path), str(tmp_path / "report.json"))
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]


def test_gaitspec_imports_neither_half():
    code = ("import sys, gaitspec, gaitspec.cli, gaitspec.atomic; bad = [m for m in sys.modules if "
            "m.split('.')[0] in ('optimise', 'validate', 'design', 'numpy', 'mujoco')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


#: Modules whose tests live in a module named otherwise, and where (the rest have
#: tests/test_<module>.py or tests/test_<package>_<module>.py).
TESTED_ELSEWHERE = {
    "optimise.bench": None,                       # make bench: timings only
    "optimise.chains": "test_batches",
    "optimise.cluster": "test_batches",
    "optimise.journal": "test_batches",
    "optimise.study": "test_batches",
    "optimise.feasibility": "test_regression",
    "optimise.gaitfile": "test_optimised_gaits",
    "optimise.layout": "test_trajectory",
    "optimise.nominal": "test_trajectory",
    "optimise.report": "test_reproduction",
    "optimise.solver": "test_solver_gradients",
    "optimise.table": "test_regression",
    "validate.bench": None,                       # make bench: timings only
    "validate.coordinates": "test_mujoco_crosscheck",
    "validate.model_check": "test_model_file",
    "validate.status": "test_model_file",
    "validate.mujoco_model": "test_model_file",
    "validate.pipeline": "test_validate_replay",
    "validate.reference": "test_validate_replay",
    "validate.rollout": "test_servo",
    "validate.trace": "test_validate_replay",
    "validate.report": "test_validate_cli",
    "validate.variants": "test_validate_failures",
    "validate.gait_source": "test_validate_cli",
    "gaitspec.cli": "test_design_cli",
    "design.figure": "test_design_range",
    "design.judge": "test_design_speed",
    "design.margins": "test_design_speed",
}


def test_every_module_has_a_test_module():
    tests = {p.stem for p in Path(__file__).parent.glob("test_*.py")}
    root = Path(__file__).resolve().parents[1]
    missing = []
    for package in ("gaitspec", "optimise", "validate", "design"):
        for path in sorted((root / package).glob("*.py")):
            name = package if path.stem == "__init__" else f"{package}.{path.stem}"
            if path.stem == "__init__" and package != "gaitspec":
                continue
            short = name.split(".")[-1]
            own = {f"test_{short}", f"test_{package}_{short}"}
            own &= tests
            home = TESTED_ELSEWHERE.get(name, "")
            if not own and home is not None and home not in tests:
                missing.append(name)
    assert not missing, f"modules without a test module: {missing}"
