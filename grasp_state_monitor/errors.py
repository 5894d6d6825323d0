"""Exception types of grasp_state_monitor.

Every error the package raises on purpose derives from :class:`GraspStateError`, so that an
application can catch the package's errors in one place. Each message names what is wrong
(the field, the file, the bag) and the rule that was broken. The subpackages define their
own types under it (e.g. ``bags.BagError``, ``sim.SimConfigError``), which keep the built-in
base they had (ValueError, RuntimeError) for existing ``except`` clauses;
test/package/test_errors.py checks every exception type of the package.
"""

from __future__ import annotations

__all__ = ['FingerConfigError', 'GraspStateError']


class GraspStateError(Exception):
    """Base class of the errors raised by grasp_state_monitor."""


class FingerConfigError(GraspStateError, ValueError):
    """A finger description (or a contact shape) breaks a validation rule.

    The message names the field and the rule, e.g.
    ``"l2: must be > 0 (got -0.04)"``.
    """
