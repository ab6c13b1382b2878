"""gprl's exceptions: each is both the builtin Python users catch and Gymnasium's own type.

The Rust core raises ``gprl._gprl.InvalidActionError`` (a ``ValueError``) and
``gprl._gprl.ResetNeededError`` (a ``RuntimeError``); :func:`translate` re-raises them as the
classes below, so ``except ValueError`` and ``except gymnasium.error.InvalidAction`` both work.
"""

from __future__ import annotations

import gymnasium as gym

from . import _gprl


class InvalidActionError(gym.error.InvalidAction, ValueError):
    """An action outside the action space (or of the wrong shape / dtype / NaN)."""


class ResetNeededError(gym.error.ResetNeeded, RuntimeError):
    """``step`` before ``reset``, or after the episode ended (without autoreset)."""


class ClosedEnvironmentError(gym.error.ClosedEnvironmentError, RuntimeError):
    """A call on a closed environment."""


def translate(exc: BaseException) -> BaseException:
    """The public exception for one raised by the Rust core (others unchanged)."""
    if isinstance(exc, _gprl.InvalidActionError):
        return InvalidActionError(str(exc))
    if isinstance(exc, _gprl.ResetNeededError):
        return ResetNeededError(str(exc))
    return exc
