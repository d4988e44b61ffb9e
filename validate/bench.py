"""Benchmark of the validator: ``python -m validate.bench [--gait-file FILE] [--steps N]``.

Times a whole validation of a 10-step replay (replay + checks) without Rerun and with a Rerun
recording saved to a temporary .rrd, and prints each as a multiple of real time (simulated
seconds per wall-clock second; targets 100x and 20x). Each is the best of ``--repeat`` runs
after one warm-up run (so that imports, the controller's design and first-call costs are not
counted), and the stages (replay, checks, recording) are shown separately.

The replay alone is then compared with MuJoCo's bare rollout of the same model and length: one
``mujoco.rollout.rollout`` call over as many samples as the replay simulates, with the torques
the replay asked for. Both are medians of ``--repeat`` runs of processor time
(``time.process_time``: what this process computed, not what other jobs on a shared machine
took) measured alternately in the same loop; the replay, a Python loop over the servo's samples,
should run at no less than ``TARGET_RATE_RATIO`` of the bare rate. The controller's design (once
per plan) and the 16-robot ensemble on both cores (wall time) are timed too. No timing is
asserted anywhere.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

TARGET_PLAIN = 100.0    # x real time without Rerun
TARGET_RECORDED = 20.0  # x real time with a Rerun recording
TARGET_RATE_RATIO = 0.25  # the replay's rate against the bare rollout's


def _replay_against_bare(plan, options, repeat: int) -> tuple[float, float, float]:
    """Median processor times (s) of the replay and of the bare rollout, and the simulated
    time."""
    import mujoco
    import mujoco.rollout
    import numpy as np

    from .mujoco_model import motor_model, replay_model
    from .replay import initial_state, replay

    trace = replay(plan, options)
    model = motor_model(replay_model(model_path=options.model_path))
    data = mujoco.MjData(model)
    qpos, qvel, _ = initial_state(model, plan)
    data.qpos[:], data.qvel[:] = qpos, qvel
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    ctrl = np.ascontiguousarray(trace.ctrl)[None]
    replays, bares = [], []
    for _ in range(repeat):
        t0 = time.process_time()
        replay(plan, options)
        t1 = time.process_time()
        mujoco.rollout.rollout(model, data, state[None], ctrl)
        t2 = time.process_time()
        replays.append(t1 - t0)
        bares.append(t2 - t1)
    return statistics.median(replays), statistics.median(bares), float(trace.t.size * trace.timestep)


def _design_time(plan, options, repeat: int) -> float:
    """Median wall time (s) of the controller's design for ``plan``, from nothing kept."""
    from . import gains
    from .replay import controller_for

    runs = []
    for _ in range(repeat):
        gains._DESIGNS.clear()
        t0 = time.perf_counter()
        controller_for(plan, options)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def _best(fn, repeat: int):
    fn()  # warm-up
    runs = [fn() for _ in range(repeat)]
    return min(runs, key=lambda o: o.wall_time)


def main(argv: list[str] | None = None) -> int:
    from .gait_source import GaitSourceError, resolve_gait
    from .gaitfile import GaitFileError, load_gait_file
    from .pipeline import ENSEMBLE_SIZE, validate_plan
    from .replay import ReplayOptions

    parser = argparse.ArgumentParser(prog="python -m validate.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--gait-file", type=Path, help="gait file (default: gait 1 at 0.5 m/s as "
                        "'validate --gait 1 --speed 0.5' finds it)")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    try:
        if args.gait_file is not None:
            plan = load_gait_file(args.gait_file)
            path = args.gait_file
        else:
            source = resolve_gait(gait=1, speed=0.5, gait_file=None,
                                  log=lambda msg: print(f"validate.bench: {msg}", file=sys.stderr))
            plan, path = source.plan, source.path
    except (GaitFileError, GaitSourceError) as exc:
        print(f"validate.bench: error: {exc}", file=sys.stderr)
        return 2
    options = ReplayOptions(steps=args.steps)
    sim_time = args.steps * plan.step_time
    print(f"{args.steps}-step validation of gait {plan.gait} at {plan.speed:.3f} m/s ({path}): "
          f"{sim_time:.2f} s simulated; best of {args.repeat} after a warm-up")
    print(f"  the controller's design (nominal, linearisation, Riccati): "
          f"{_design_time(plan, options, max(args.repeat, 3)):.2f} s (median, once per plan)")
    plain = _best(lambda: validate_plan(plan, options), args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        recorded = _best(lambda: validate_plan(plan, options, rrd=rrd), args.repeat)
        size = rrd.stat().st_size
    for name, outcome, target in (("without Rerun", plain, TARGET_PLAIN),
                                  ("with Rerun", recorded, TARGET_RECORDED)):
        factor = sim_time / outcome.wall_time
        print(f"  {name:<14} {outcome.wall_time * 1e3:7.1f} ms = {factor:6.1f}x real time "
              f"(target {target:g}x: {'met' if factor >= target else 'NOT met'}); replay "
              f"{outcome.replay_time * 1e3:.1f} ms, checks {outcome.check_time * 1e3:.1f} ms, "
              f"recording {outcome.record_time * 1e3:.1f} ms")
    print(f"  recording size {size / 1e6:.1f} MB")
    for clock in ("event", "plan"):
        replay_time, bare_time, simulated = _replay_against_bare(
            plan, ReplayOptions(steps=args.steps, clock=clock), max(args.repeat, 5))
        ratio = bare_time / replay_time
        print(f"  replay alone, {clock} clock: {simulated / replay_time:6.1f}x real time; bare "
              f"rollout of the same {simulated:.2f} s {simulated / bare_time:6.1f}x; replay rate "
              f"{ratio:.1%} of the bare rate (target {TARGET_RATE_RATIO:.0%}: "
              f"{'met' if ratio >= TARGET_RATE_RATIO else 'NOT met'}; medians of processor time)")
    walls = []
    for _ in range(max(args.repeat // 2, 2)):
        t0 = time.perf_counter()
        validate_plan(plan, options, ensemble=ENSEMBLE_SIZE)
        walls.append(time.perf_counter() - t0)
    print(f"  nominal replay and the {ENSEMBLE_SIZE}-robot ensemble on both cores: "
          f"{statistics.median(walls):.2f} s wall (median), "
          f"{(ENSEMBLE_SIZE + 1) * sim_time / statistics.median(walls):.0f}x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
