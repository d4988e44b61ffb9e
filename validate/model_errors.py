"""Model errors a real robot has, for the robustness ensemble (``validate --ensemble N``).

A plan is optimised on nominal parameters; the robot it runs on differs. Each ``ModelError``
is one such robot, applied to the replay model and its controller:

- link masses and pitch inertias, each scaled by a factor in 1 +- ``MASS_SPREAD``;
- floor and sole friction drawn from ``FRICTION_RANGE``;
- joint encoder offsets in +- ``JOINT_OFFSET``: the controller sees q + offset, so its
  feedback pulls the true joint to q_ref - offset;
- each actuator's torque gain in 1 +- ``TORQUE_GAIN_SPREAD`` (a motor constant or gear loss:
  the applied torque, feedforward and feedback alike, is scaled);
- the servo's measurement delay, a whole number of samples in ``DELAY_SAMPLES`` (``servo``:
  every measurement, the event signals included, that many samples old). The controller knows
  its measurements' age (time stamps) and predicts over it; it knows none of the other errors.

Robot i of an ensemble is drawn from its own generator, ``numpy.random.default_rng((seed, i))``,
so a given seed gives the same robots bit for bit, and the first m robots of a larger ensemble
are those of the smaller one.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from .servo import SERVO_PERIOD

#: Link masses and inertias: +-5 %, a careful CAD model's error on a built robot.
MASS_SPREAD = 0.05
#: Friction coefficient of floor and soles: rubber on a dry floor ranges about this.
FRICTION_RANGE = (0.5, 0.9)
#: Joint encoder offsets: +-0.01 rad, a joint zeroed by eye against a jig.
JOINT_OFFSET = 0.01  # rad
#: Actuator torque gain: +-5 %, a motor constant's spread over temperature.
TORQUE_GAIN_SPREAD = 0.05
#: Measurement delay: 0 to 3 samples of the 1 ms servo (a bus cycle plus filtering on a
#: hobby-grade joint), drawn uniformly among them.
DELAY_SAMPLES = (0, 3)
ENSEMBLE_SEED = 20240  # fixed: the ensemble, like every replay, is reproducible bit for bit
#: Bodies whose mass is perturbed: every body of the robot (MuJoCo body 0 is the world).
ROBOT_BODIES = ("trunk", "thigh1", "shin1", "foot1", "thigh2", "shin2", "foot2")


@dataclass(frozen=True)
class ModelError:
    """One perturbed robot. mass_scale (7,) per ``ROBOT_BODIES``; joint_offset and torque_gain
    (6,) in the actuator order; friction None keeps the model's; delay in s (a whole number of
    servo samples), None the replay's own."""

    mass_scale: tuple[float, ...] = (1.0,) * 7
    friction: float | None = None
    joint_offset: tuple[float, ...] = (0.0,) * 6
    torque_gain: tuple[float, ...] = (1.0,) * 6
    delay: float | None = None

    def describe(self) -> str:
        mass = np.asarray(self.mass_scale) - 1
        friction = "model" if self.friction is None else f"{self.friction:.2f}"
        return (f"mass {mass.min():+.1%}..{mass.max():+.1%}, friction {friction}, offsets "
                f"|{np.abs(self.joint_offset).max() * 1e3:.1f}| mrad, torque gain "
                f"{min(self.torque_gain):.3f}..{max(self.torque_gain):.3f}, delay "
                + ("the servo's" if self.delay is None else f"{self.delay * 1e3:.0f} ms"))


NOMINAL = ModelError()


def sample_model_errors(count: int, *, seed: int = ENSEMBLE_SEED) -> tuple[ModelError, ...]:
    """``count`` robots drawn uniformly from the ranges above (seeded)."""
    if count < 0:
        raise ValueError(f"ensemble size must be non-negative, got {count}")
    return tuple(_robot(np.random.default_rng((seed, i))) for i in range(count))


def _robot(rng: np.random.Generator) -> ModelError:
    mass = rng.uniform(1 - MASS_SPREAD, 1 + MASS_SPREAD, len(ROBOT_BODIES))
    friction = rng.uniform(*FRICTION_RANGE)
    offset = rng.uniform(-JOINT_OFFSET, JOINT_OFFSET, 6)
    gain = rng.uniform(1 - TORQUE_GAIN_SPREAD, 1 + TORQUE_GAIN_SPREAD, 6)
    delay = int(rng.integers(DELAY_SAMPLES[0], DELAY_SAMPLES[1] + 1)) * SERVO_PERIOD
    return ModelError(mass_scale=tuple(float(v) for v in mass), friction=float(friction),
                      joint_offset=tuple(float(v) for v in offset),
                      torque_gain=tuple(float(v) for v in gain), delay=delay)


#: The families of model error, each with the ``ModelError`` fields it sets, in the order the
#: ensemble draws them.
ERROR_FAMILIES = {"masses": ("mass_scale",), "friction": ("friction",),
                  "offsets": ("joint_offset",), "torque gains": ("torque_gain",),
                  "delay": ("delay",)}


def one_family(error: ModelError, family: str) -> ModelError:
    """The robot with only ``family``'s errors of ``error``, nominal in every other family."""
    if family not in ERROR_FAMILIES:
        raise ValueError(f"unknown model-error family {family!r}: one of "
                         f"{', '.join(ERROR_FAMILIES)}")
    return dataclasses.replace(NOMINAL, **{f: getattr(error, f) for f in ERROR_FAMILIES[family]})


def perturbed_model(model: mujoco.MjModel, error: ModelError, *,
                    contact_geoms: tuple[str, ...]) -> mujoco.MjModel:
    """A copy of ``model`` with the error's masses, inertias and friction (on ``contact_geoms``,
    since MuJoCo takes the larger friction of a contact's two geoms). Gains, offsets and delay
    are the servo's: ``replay`` applies them."""
    out = copy.deepcopy(model)
    for name, scale in zip(ROBOT_BODIES, error.mass_scale, strict=True):
        b = out.body(name).id
        out.body_mass[b] *= scale
        out.body_inertia[b] *= scale
    if error.friction is not None:
        for name in contact_geoms:
            out.geom_friction[out.geom(name).id, 0] = error.friction
    return out


__all__ = ["DELAY_SAMPLES", "ENSEMBLE_SEED", "ERROR_FAMILIES", "FRICTION_RANGE", "JOINT_OFFSET",
           "MASS_SPREAD", "ModelError", "NOMINAL", "ROBOT_BODIES", "TORQUE_GAIN_SPREAD",
           "one_family", "perturbed_model", "sample_model_errors"]
