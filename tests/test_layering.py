"""Which package may import which: validate never imports optimise at run time, and gaitspec,
their shared contract, imports neither."""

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
            if name.split('.')[0] == 'optimise':
                raise ImportError('validate imported ' + name)
    sys.meta_path.insert(0, _Block())
""")


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCK_OPTIMISE + textwrap.dedent(code), *args],
                          capture_output=True, text=True)


def test_no_validate_module_imports_optimise_except_at_build_time():
    assert validate.BUILD_TIME_MODULES == ("model_builder",)
    result = _run("""
        import importlib, pkgutil, validate
        for m in pkgutil.iter_modules(validate.__path__):
            if m.name not in validate.BUILD_TIME_MODULES:
                importlib.import_module('validate.' + m.name)
    """)
    assert result.returncode == 0, result.stderr


def test_the_model_builder_is_the_only_module_that_names_optimise():
    # Read, not imported: the builder needs the optional dm_control.
    importers = set()
    for path in Path(validate.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            if any(n.split(".")[0] == "optimise" for n in names):
                importers.add(path.stem)
    assert importers == set(validate.BUILD_TIME_MODULES)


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
    code = ("import sys, gaitspec; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('optimise', 'validate', 'numpy', 'mujoco')]; print(bad); sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


#: Modules whose tests live in a module named otherwise, and where (the rest have
#: tests/test_<module>.py, or tests/test_validate_<module>.py for the validator's).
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
    "validate.servo": "test_model_file",
    "validate.status": "test_model_file",
    "validate.mujoco_model": "test_model_file",
    "validate.pipeline": "test_validate_replay",
    "validate.reference": "test_validate_replay",
    "validate.report": "test_validate_cli",
    "validate.variants": "test_validate_failures",
    "validate.gait_source": "test_validate_cli",
    "validate.range_figure": "test_speed_range",
}


def test_every_module_has_a_test_module():
    tests = {p.stem for p in Path(__file__).parent.glob("test_*.py")}
    root = Path(__file__).resolve().parents[1]
    missing = []
    for package in ("gaitspec", "optimise", "validate"):
        for path in sorted((root / package).glob("*.py")):
            name = package if path.stem == "__init__" else f"{package}.{path.stem}"
            if path.stem == "__init__" and package != "gaitspec":
                continue
            short = name.split(".")[-1]
            own = {f"test_{short}"} | ({f"test_validate_{short}"} if package == "validate" else set())
            own &= tests
            home = TESTED_ELSEWHERE.get(name, "")
            if not own and home is not None and home not in tests:
                missing.append(name)
    assert not missing, f"modules without a test module: {missing}"
