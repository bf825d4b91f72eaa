"""Outcome of an integration: a status code whose member carries a human message.

Pure module. The compiled loops return the integer value; Python code turns it into
`Status` and, where asked to, into an `IntegrationError` (numerical failure is a value,
never a silent NaN).
"""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Result of `advance`: SUCCESS or the reason the integration stopped."""

    SUCCESS = 0
    MAX_STEPS = 1
    STEP_TOO_SMALL = 2
    NONFINITE = 3
    OUTPUT_FULL = 4

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.SUCCESS: 'integration reached the target time',
    Status.MAX_STEPS: 'the step budget (max_steps) ran out before the target time; '
                      'raise max_steps or loosen the tolerances',
    Status.STEP_TOO_SMALL: 'the step size fell below the floor of the time resolution; '
                           'the problem is too stiff or discontinuous for these tolerances',
    Status.NONFINITE: 'the state became non-finite (NaN or inf) and step-size reduction '
                      'did not recover it',
    Status.OUTPUT_FULL: 'the output buffer is full (internal error: buffer sized too small)',
}
