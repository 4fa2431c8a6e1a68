"""The one error hierarchy of the flexlink packages (pure: no ROS import).

Every error the suite raises on purpose derives from :class:`FlexlinkError`. Those that
mean "the user's configuration is wrong" (a parameter, a preset, an experiment file, a
command line) derive from :class:`ConfigurationError`: a ``main()`` catches exactly that,
prints its one line and exits 2; anything else is a bug and shows its traceback.

Both also derive from ``ValueError``. A run that went through but failed (a study's
job, a diverged run) exits :data:`EXIT_FAILED`.
"""

from __future__ import annotations

__all__ = [
    "EXIT_CONFIG",
    "EXIT_FAILED",
    "ConfigurationError",
    "ConversionError",
    "FlexlinkError",
    "InputError",
]

#: the exit status of a ``main()`` refused by a :class:`ConfigurationError`
EXIT_CONFIG = 2
#: the exit status of a command whose runs (some of them) failed
EXIT_FAILED = 1


class FlexlinkError(ValueError):
    """Base of every error the flexlink packages raise on purpose."""


class ConfigurationError(FlexlinkError):
    """A configuration (parameter, preset, experiment, command line) is invalid; nothing
    was started with it."""


class InputError(FlexlinkError):
    """A message, file or measurement received at run time is invalid; it is rejected
    (counted and reported), never applied."""


class ConversionError(InputError):
    """A message cannot be read into the expected arrays: malformed bytes, wrong size or
    names, or non-finite values."""
