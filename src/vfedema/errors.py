"""The errors a user can cause, and fix: one small hierarchy, caught once by the CLI.

Everything the tool refuses because of its input (a configuration value, a file, an
output directory, a run that cannot resume) raises a :class:`UserError`; the CLI prints
its message on one line and exits with status 2 (a traceback only with ``--debug`` or
``VFEDEMA_DEBUG=1``). Any other exception is a bug: the CLI shows its traceback and
says so. Each class also derives from the builtin exception it refines, so code that
catches ``ValueError`` or ``OSError`` keeps working.
"""

from __future__ import annotations


class UserError(Exception):
    """Input the tool cannot use; the message names the file, key or value and what to do."""


class InputFileError(UserError, ValueError):
    """A file the tool reads is missing, a directory, not text, not JSON/TOML/HDF5/.npy,
    truncated, or holds something else than it should."""


class MissingFileError(InputFileError, FileNotFoundError):
    """A file the tool reads does not exist."""


class OutputPathError(UserError, OSError):
    """A place the tool writes cannot take the output (not a directory, not writable,
    the disk or a file-size limit is full)."""


class ResumeError(UserError, RuntimeError):
    """A stored run that cannot be continued as asked (another configuration, another
    mesh, nothing stored yet)."""


class ParameterError(UserError, ValueError):
    """A parameter out of its range or of the wrong kind (the message names it, its
    value and what is allowed)."""


class RunFailedError(UserError, RuntimeError):
    """A voicing run that a command needs failed (an inverted element, a diverging
    Newton solve); the message gives the p_sub and why."""
