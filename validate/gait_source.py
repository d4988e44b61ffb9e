"""Where the gait to validate comes from: a given file, a designed gait of the committed range,
the cache, or the optimiser (subprocess).

Designed gaits. At a speed the committed validated range holds (``RANGE_TABLE``, written by
``design range``), ``validate --gait G --speed V`` replays that speed's designed gait file
(``reports/gaits/``) and quotes the range's verdict on it, so that the main command and the
headline table agree on every machine (``--fresh`` optimises instead).

``validate`` never imports ``optimise``: elsewhere, without ``--gait-file``, it looks for the cached gait
``.cache/gaits/gait{g}_v{V:.3f}_walkable.json`` (no suffix for the paper profile) under the
current directory and, if it is missing, runs

    optimise --gait G --speed V [--profile paper] --out CACHEFILE

as a child process (the console script next to this Python, else ``python -m optimise.cli``),
which writes the file there. Problems raise ``GaitSourceError`` with a one-line message.

A cached gait is used only if the optimiser that made it is the one installed now: beside each
file the cache keeps ``CACHEFILE.optimiser``, a digest of the ``optimise`` package's source and
shipped seeds (and of ``gaitspec``, the file's contract) when the file was made
(``optimiser_digest``; the packages are located, not imported). A missing or different digest
means the gait is optimised again, so a changed optimiser (a new design margin, a solver fix)
never serves a stale plan.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from gaitspec import RANGE_SCHEMA, gait_file_name, torque_limit_suffix
from gaitspec.atomic import read_json, write_text_atomic

from .gaitfile import GaitFileError, GaitPlan, load_gait_file

#: Progress lines (which gait is used, the optimiser's output); ``validate``'s command shows them.
_log = logging.getLogger("validate")

DEFAULT_CACHE_DIR = Path(".cache") / "gaits"
#: Two speeds that format alike at 3 decimals (the cache key and the optimiser's file name) are
#: the same gait; a file must match the requested speed to that precision.
SPEED_MATCH = 5e-4  # m/s
#: The optimiser's design-margin profiles (``optimise --profile``); "paper" adds none.
PROFILES = ("walkable", "paper")
#: The profile of the main job: margins chosen for walking in the validator's physics.
DEFAULT_PROFILE = "walkable"
OPTIMISER_TIMEOUT = 1800.0  # s: a single speed solves in seconds to minutes; beyond this it hangs


class GaitSourceError(ValueError):
    """The requested gait cannot be provided (bad request, bad file, optimiser failure)."""


#: The project's own folder (the gait files and tables below are the repository's).
PROJECT_ROOT = Path(__file__).resolve().parents[1]


def range_table(torque_limits: dict[str, float] | None = None) -> Path:
    """The committed validated range (``design range``) of the robot with ``torque_limits``."""
    return PROJECT_ROOT / "reports" / f"validated_range{torque_limit_suffix(torque_limits)}.json"


@dataclass(frozen=True)
class GaitSource:
    """The plan and how it was obtained: ``kind`` is "file", "designed", "cache" or
    "optimiser"; ``row``: the range table's row of a designed gait."""

    plan: GaitPlan
    path: Path
    kind: str
    row: dict | None = None
    #: The range document a designed gait comes from (its settings: steps, ensemble, servo).
    table: dict | None = None


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise GaitSourceError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")


def profile_suffix(profile: str) -> str:
    """The file-name suffix of a profile's cached gaits and reports: none for the paper's."""
    _check_profile(profile)
    return "" if profile == "paper" else f"_{profile}"


def cache_path(gait: int, speed: float, *, profile: str = DEFAULT_PROFILE,
               cache_dir: Path = DEFAULT_CACHE_DIR,
               torque_limits: dict[str, float] | None = None) -> Path:
    _check_profile(profile)
    return Path(cache_dir) / gait_file_name(gait, speed, profile, torque_limits)


#: What a cache entry's provenance covers: the optimiser's source and its shipped seeds.
DIGEST_SUFFIXES = (".py", ".json")
DIGEST_SIDECAR = ".optimiser"  # appended to the cache file's name


def optimiser_digest(package_dirs: list[Path] | None = None) -> str | None:
    """Digest (16 hex digits) of the ``optimise`` package's ``.py`` and ``.json`` files, by
    relative path and content; None if the package cannot be found. ``package_dirs``: the
    package's directories (default: located with ``importlib.util.find_spec``, which does not
    import it)."""
    if package_dirs is None:
        package_dirs = []
        for package in ("optimise", "gaitspec"):  # the optimiser and the file contract it writes to
            spec = importlib.util.find_spec(package)
            if spec is None or not spec.submodule_search_locations:
                return None
            package_dirs += [Path(d) for d in spec.submodule_search_locations]
    digest = hashlib.sha256()
    for root in package_dirs:
        files = sorted(p for p in Path(root).rglob("*")
                       if p.suffix in DIGEST_SUFFIXES and "__pycache__" not in p.parts and p.is_file())
        for p in files:
            digest.update(p.relative_to(root).as_posix().encode() + b"\0")
            digest.update(p.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def digest_path(path: Path) -> Path:
    """The provenance file kept beside the cache file ``path``."""
    return path.with_name(path.name + DIGEST_SIDECAR)


def write_cache_digest(path: Path, digest: str | None = None) -> None:
    """Record that the cache file ``path`` was made by the optimiser of ``digest`` (default: the
    installed one)."""
    digest = optimiser_digest() if digest is None else digest
    if digest is not None:
        write_text_atomic(digest_path(path), digest + "\n")


def cache_is_current(path: Path, digest: str | None = None) -> bool:
    """True if the cache file ``path`` was made by the optimiser of ``digest`` (default: the
    installed one); a file of unknown origin is not current. With no optimiser installed to
    compare against, any cached file is used."""
    digest = optimiser_digest() if digest is None else digest
    if digest is None:
        return True
    marker = digest_path(path)
    return marker.is_file() and marker.read_text().strip() == digest


def optimiser_command(gait: int, speed: float, out: Path, *, profile: str = DEFAULT_PROFILE,
                      margins: dict[str, float] | None = None,
                      warm_start: Path | None = None, split: str | None = None,
                      torque_limits: dict[str, float] | None = None,
                      knots: tuple[int, int] | None = None) -> list[str]:
    """The optimiser's command line (console script if installed beside this Python);
    ``margins`` override single design margins of the profile; ``warm_start``: a gait file of
    the same gait whose solution is the first start point; ``split``: the double-support torque
    split, if not the profile's; ``torque_limits``: {joint: N*m} in place of Table IV's;
    ``knots``: (single, double support) spline knots, if not the paper's."""
    _check_profile(profile)
    script = shutil.which("optimise", path=str(Path(sys.executable).parent))
    base = [script] if script else [sys.executable, "-m", "optimise.cli"]
    extra = [arg for name, value in sorted((margins or {}).items())
             for arg in ("--margin", f"{name}={value!r}")]
    return base + ["--gait", str(gait), "--speed", f"{speed:.3f}", "--profile", profile,
                   "--out", str(out)] + extra + (
        [] if warm_start is None else ["--warm-start", str(warm_start)]) + (
        [] if split is None else ["--split", split]) + [
        arg for joint, limit in (torque_limits or {}).items()
        for arg in ("--torque-limit", f"{joint}={limit!r}")] + (
        [] if knots is None else ["--knots", f"{knots[0]},{knots[1]}"])


def _check_match(plan: GaitPlan, gait: int | None, speed: float | None, path: Path) -> None:
    if gait is not None and gait != plan.gait:
        raise GaitSourceError(f"--gait {gait} does not match gait file {path} (gait {plan.gait})")
    if speed is not None and abs(speed - plan.speed) > SPEED_MATCH:
        raise GaitSourceError(f"--speed {speed:g} does not match gait file {path} "
                              f"(speed {plan.speed:g} m/s)")


def _load(path: Path) -> GaitPlan:
    try:
        return load_gait_file(path)
    except GaitFileError as exc:
        raise GaitSourceError(str(exc)) from None


def run_optimiser(gait: int, speed: float, out: Path, *, profile: str = DEFAULT_PROFILE,
                  margins: dict[str, float] | None = None, warm_start: Path | None = None,
                  split: str | None = None, torque_limits: dict[str, float] | None = None,
                  knots: tuple[int, int] | None = None, log=_log.info) -> None:
    """Run the optimiser into ``out``; raise ``GaitSourceError`` if it writes no gait file."""
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = optimiser_command(gait, speed, out, profile=profile, margins=margins,
                            warm_start=warm_start, split=split, torque_limits=torque_limits,
                            knots=knots)
    log(f"running the optimiser: {' '.join(cmd)}")
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=OPTIMISER_TIMEOUT)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise GaitSourceError(f"could not run the optimiser: {exc}") from None
    for line in result.stdout.strip().splitlines():
        log(f"  optimise: {line}")
    if not out.is_file():
        last = (result.stderr.strip().splitlines() or ["no message"])[-1]
        raise GaitSourceError(f"the optimiser wrote no gait file (exit {result.returncode}): {last}")


def designed_gait(gait: int, speed: float, *, torque_limits: dict[str, float] | None = None,
                  table: Path | None = None) -> tuple[Path, dict, dict] | None:
    """(gait file, row, document) of ``gait`` at ``speed`` in the committed validated range, if
    the range designed that speed (to ``SPEED_MATCH``) and its gait file is there; None
    otherwise."""
    table = range_table(torque_limits) if table is None else Path(table)
    if not table.is_file():
        return None
    try:
        doc = read_json(table)
    except (OSError, ValueError):
        raise GaitSourceError(f"the validated range {table} cannot be read") from None
    if doc.get("schema") != RANGE_SCHEMA:
        return None
    rows = doc.get("gaits", {}).get(str(gait), {}).get("speeds", {})
    for key, row in rows.items():
        if abs(float(key) - speed) <= SPEED_MATCH and row.get("gait_file"):
            path = Path(row["gait_file"])
            path = path if path.is_absolute() else PROJECT_ROOT / path
            return (path, row, doc) if path.is_file() else None
    return None


def resolve_gait(*, gait: int | None, speed: float | None, gait_file: Path | None,
                 profile: str | None = None, cache_dir: Path = DEFAULT_CACHE_DIR,
                 torque_limits: dict[str, float] | None = None, fresh: bool = False,
                 log=_log.info) -> GaitSource:
    """The gait to validate: ``gait_file`` if given (and matching ``gait``/``speed``), else the
    designed gait of the committed range at that speed (unless ``fresh`` or another
    ``profile`` than the walkable one is asked for), else the cached optimised gait of
    ``profile`` (default ``DEFAULT_PROFILE``) for a robot with ``torque_limits`` (default
    Table IV's), else a fresh optimiser run cached for next time. A profile chooses how the
    optimiser is run, so it cannot go with a gait file."""
    if gait_file is not None and profile is not None:
        raise GaitSourceError("--profile chooses how the optimiser makes the gait; it cannot be "
                              "combined with --gait-file")
    profile = profile or DEFAULT_PROFILE
    if gait_file is not None:
        path = Path(gait_file)
        plan = _load(path)
        _check_match(plan, gait, speed, path)
        return GaitSource(plan=plan, path=path, kind="file")
    if gait is None or speed is None:
        raise GaitSourceError("give --gait and --speed (or --gait-file FILE)")
    if not fresh and profile == DEFAULT_PROFILE:
        found = designed_gait(gait, speed, torque_limits=torque_limits)
        if found is not None:
            path, row, doc = found
            log(f"using the designed gait of the validated range, {path}")
            plan = _load(path)
            _check_match(plan, gait, speed, path)
            return GaitSource(plan=plan, path=path, kind="designed", row=row, table=doc)
    path = cache_path(gait, speed, profile=profile, cache_dir=cache_dir,
                      torque_limits=torque_limits)
    digest = optimiser_digest()
    if path.is_file() and cache_is_current(path, digest):
        log(f"using the cached optimised gait {path}")
        plan = _load(path)
        _check_match(plan, gait, speed, path)
        return GaitSource(plan=plan, path=path, kind="cache")
    if path.is_file():
        log(f"the cached gait {path} was not made by the installed optimiser: optimising again")
        path.unlink()
    else:
        log(f"no cached gait at {path}")
    run_optimiser(gait, speed, path, profile=profile, torque_limits=torque_limits, log=log)
    write_cache_digest(path, digest)
    plan = _load(path)
    _check_match(plan, gait, speed, path)
    log(f"cached the optimised gait in {path}")
    return GaitSource(plan=plan, path=path, kind="optimiser")
