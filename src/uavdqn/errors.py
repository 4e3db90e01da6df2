"""The one base class of the errors a user can fix.

Every error raised for bad input (a config field, a city file, a checkpoint, an OSM import, a
run folder in use, an optional extra not installed) is a :class:`UserError`; each also keeps
the built-in class it always had (``ValueError``, ``RuntimeError``, ``ImportError``), so code
that catches those still does. The ``uavdqn`` command prints a ``UserError`` (and an
``OSError``, a ``ValueError`` of a bad argument) as one line; anything else is a bug and keeps
its traceback.
"""

from __future__ import annotations


class UserError(Exception):
    """Bad input or a missing piece the user can fix; the message names the problem and the fix."""


class GenerationError(UserError, RuntimeError):
    """A city or a route could not be drawn under the given rules (too dense a spec)."""


class MissingExtraError(UserError, ImportError):
    """A feature needs an optional dependency that is not installed; the message says which."""


class ClusterUnreachableError(UserError, ConnectionError):
    """``--address`` names a Ray cluster that does not answer."""
