"""The one pass/fail enum of the validator: model checks, replay checks and verdicts."""

from __future__ import annotations

import enum


class CheckStatus(enum.Enum):
    PASS = "pass"
    FAIL = "fail"


__all__ = ["CheckStatus"]
