"""The decision vector P of each gait (Tables II and III), entry by entry.

A step starts just after the landing impact with the double support (duration ``t_ds``), followed
by the single support (``t_ss = step_length / speed - t_ds``), and ends at the next landing.
T_DS enters P as the fraction ``t_ds / T`` of the step time T (a one-to-one change of variable at
a given speed and step length), so that every point inside the bounds has t_ss > 0. Each
phase's independent coordinates (``optimise.phases``) are clamped cubic splines on equally spaced
knots (``optimise.splines``). Their start values and slopes come from the previous phase (through
an impact where there is one), their end values and slopes from P:

- double support starts at the relabelled landing configuration with the post-impact rates;
- single support starts at the end of double support (gait 2: after the forefoot impact);
- single support ends at the landing configuration, with the rates ``ss_end_rates``.

Layout, in order (``GaitLayout.describe()`` prints it with offsets):

========================= ================================ ============ =======================
block                     entries                          size         unit
========================= ================================ ============ =======================
``step_length``           advance of the stance origin     1            m
``ds_fraction``           t_ds / step time                 1            -
``landing_hip``           hip x (from the stance origin),  2            m
                          hip y, at landing
``landing_trunk``         q5 at landing                    1            rad
``landing_swing_foot``    qf2 at landing (gait 2 only)     1            rad
``ds_end_config``         qf2, q1, q2, q5 at the end of    4            rad
                          double support (gait 2: qf1 = 0)
``ds_end_rates``          rates of the DS independent      4 (gait 1),  rad/s
                          coordinates at its end (gait 2:  5 (gait 2)
                          before the forefoot impact)
``ds_knots``              DS independent coordinates at    (n_ds-2) *   rad
                          the interior knots, knot-major   (4 or 5)
``ss_knots``              qf2, q1, q2, q3, q4, q5 at the   (n_ss-2) * 6 rad
                          interior SS knots, knot-major
``ss_end_rates``          qf2, q1, q2, q3, q4, q5 rates    6            rad/s
                          just before landing
========================= ================================ ============ =======================

Totals: gait 1 ``4 n_ds + 6 n_ss - 1`` (31 for the paper's n_ss = 4, n_ds = 2); gait 2
``5 n_ds + 6 n_ss - 1`` (32 for n_ss = 3, n_ds = 3), as in Tables II and III. "Knot-major" means
the entries of the first interior knot come first, in the coordinate order given.

The step length here is the true advance per step (docs/paper.md, erratum 3), so ``step_length / speed`` is
the step time and ``speed`` is the mean forward speed of the hip. The paper's d (front heel to
rear toe at landing) is ``step_length - L_f`` for gait 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .complex_step import as_array
from .phases import DOUBLE_SUPPORT, SINGLE_SUPPORT

DS_END_CONFIG = ("qf2", "q1", "q2", "q5")


@dataclass(frozen=True)
class Block:
    """A contiguous run of P. scale: typical magnitude (the solver works on P / scale);
    lower/upper: simple bounds, per entry."""

    name: str
    size: int
    scale: float
    lower: float
    upper: float
    entries: tuple[str, ...]


@dataclass(frozen=True)
class GaitLayout:
    """Layout of P for one gait and knot counts. Use ``GaitLayout.for_gait(gait, ...)``."""

    gait: int
    n_ss: int
    n_ds: int
    blocks: tuple[Block, ...]

    @classmethod
    def for_gait(cls, gait: int, *, n_ss: int | None = None, n_ds: int | None = None) -> "GaitLayout":
        if gait not in (1, 2):
            raise ValueError(f"gait must be 1 or 2, got {gait!r}")
        n_ss = (4 if gait == 1 else 3) if n_ss is None else n_ss
        n_ds = (2 if gait == 1 else 3) if n_ds is None else n_ds
        if n_ss < 2 or n_ds < 2:
            raise ValueError(f"knot counts must be at least 2, got n_ss={n_ss}, n_ds={n_ds}")
        names = ("qf1", "qf2", "q1", "q2", "q3", "q4", "q5", "x", "y")
        ds_ind = tuple(names[i] for i in DOUBLE_SUPPORT[gait].independent)
        ss_ind = tuple(names[i] for i in SINGLE_SUPPORT.independent)
        knot = lambda k, ind: tuple(f"{c}@k{k}" for c in ind)  # noqa: E731
        blocks = [
            Block("step_length", 1, 0.3, 0.10, 1.20, ("step_length",)),
            Block("ds_fraction", 1, 0.2, 0.01, 0.6, ("t_ds/T",)),
            Block("landing_hip", 2, 0.3, -0.8, 1.2, ("hip_x", "hip_y")),
            Block("landing_trunk", 1, 0.2, -0.6, 0.6, ("q5",)),
        ]
        if gait == 2:
            blocks.append(Block("landing_swing_foot", 1, 0.2, 0.0, 0.8, ("qf2",)))
        blocks += [
            Block("ds_end_config", 4, 0.3, -1.5, 1.5, DS_END_CONFIG),
            Block("ds_end_rates", len(ds_ind), 2.0, -20.0, 20.0, tuple(f"d{c}" for c in ds_ind)),
            Block("ds_knots", (n_ds - 2) * len(ds_ind), 0.3, -1.5, 1.5,
                  sum((knot(k, ds_ind) for k in range(1, n_ds - 1)), ())),
            Block("ss_knots", (n_ss - 2) * 6, 0.3, -1.5, 1.5,
                  sum((knot(k, ss_ind) for k in range(1, n_ss - 1)), ())),
            Block("ss_end_rates", 6, 2.0, -20.0, 20.0, tuple(f"d{c}" for c in ss_ind)),
        ]
        return cls(gait, n_ss, n_ds, tuple(b for b in blocks if b.size > 0))

    @property
    def n_params(self) -> int:
        return sum(b.size for b in self.blocks)

    @property
    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for b in self.blocks:
            out[b.name] = slice(start, start + b.size)
            start += b.size
        return out

    @property
    def entry_names(self) -> tuple[str, ...]:
        return sum((b.entries for b in self.blocks), ())

    def _per_entry(self, attr: str) -> np.ndarray:
        return np.concatenate([np.full(b.size, getattr(b, attr)) for b in self.blocks])

    @property
    def scale(self) -> np.ndarray:
        return self._per_entry("scale")

    @property
    def lower(self) -> np.ndarray:
        return self._per_entry("lower")

    @property
    def upper(self) -> np.ndarray:
        return self._per_entry("upper")

    def unpack(self, params) -> dict[str, np.ndarray]:
        """P (..., n_params) -> {block name: (..., size)} (views)."""
        params = as_array(params)  # complex for a complex-step derivative
        if params.shape[-1:] != (self.n_params,):
            raise ValueError(f"P for gait {self.gait} (n_ss={self.n_ss}, n_ds={self.n_ds}) must have "
                             f"{self.n_params} entries, got shape {params.shape}")
        return {name: params[..., sl] for name, sl in self.slices.items()}

    def pack(self, blocks: dict[str, np.ndarray]) -> np.ndarray:
        """{block name: (..., size)} -> P (..., n_params); every block must be present."""
        missing = [b.name for b in self.blocks if b.name not in blocks]
        extra = sorted(set(blocks) - {b.name for b in self.blocks})
        if missing or extra:
            raise ValueError(f"blocks missing {missing}, unknown {extra}")
        parts = [np.asarray(blocks[b.name], dtype=float) for b in self.blocks]
        for b, part in zip(self.blocks, parts, strict=True):
            if part.shape[-1:] != (b.size,):
                raise ValueError(f"block {b.name} must have {b.size} entries, got shape {part.shape}")
        lead = np.broadcast_shapes(*(p.shape[:-1] for p in parts))
        return np.concatenate([np.broadcast_to(p, lead + p.shape[-1:]) for p in parts], -1)

    def describe(self) -> str:
        """The layout as a table: offset, block, entry."""
        lines = [f"gait {self.gait}: n_ss={self.n_ss}, n_ds={self.n_ds}, {self.n_params} parameters"]
        for i, (name, entry) in enumerate(zip(
                sum(((b.name,) * b.size for b in self.blocks), ()), self.entry_names, strict=True)):
            lines.append(f"  P[{i:2d}]  {name:<19} {entry}")
        return "\n".join(lines)
