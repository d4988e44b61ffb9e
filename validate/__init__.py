"""The MuJoCo half of the project: the model, and the validation of optimised gaits in it.

Modules (one responsibility each):

=================  ===========================================================================
mujoco_model       loads and checks the MJCF model
coordinates        paper coordinates <-> MuJoCo qpos
model_check        the plan-free model checks of ``validate model`` (stand, torque steps, toe pivots)
gaitfile           reads and checks a gait file -> GaitPlan
gait_source        the gait to validate: given file, cache, or optimiser subprocess
reference          the plan over N steps (legs swapped, x advanced) at any time
replay             sensors, PD actuators, initial state, one mujoco.rollout -> SimTrace
events             debounced contact parts, liftoff / touchdown / forefoot events
checks             every check against the plan -> Validation (CheckResult rows)
pipeline           validate_plan(): replay + checks (+ recording); the API entry point
recording          the Rerun recording and its blueprint (the only module that logs)
report             the printed table and the JSON report
table              ``validate table``: the verdicts on every feasible row of a feasibility table
variants           gait documents made to fail (tests, demonstrations)
bench              wall time of a 10-step validation, as multiples of real time
cli                the ``validate`` command
=================  ===========================================================================

``validate`` imports nothing from ``optimise`` or ``design``: it reads gait files, shares only
the file's contract (``gaitspec``) and runs the optimiser as a child process when it needs a
gait that no file provides. The model file it loads is written by ``design.model_builder``
(``make model``); ``tests/test_layering.py`` holds the packages to this.
"""
