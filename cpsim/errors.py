"""Exceptions a user can cause; the CLI turns them into one line on stderr and exit code 2."""

from __future__ import annotations


class CpsimError(Exception):
    """Base class of every error caused by bad input (files, names, values)."""


class InputError(CpsimError, ValueError):
    """Bad input data: NaN or inf, wrong shapes, non-increasing time, too few samples."""


class PolicyFileError(CpsimError):
    """A policy file that is missing, corrupt, or of an unknown format version."""


class ScenarioError(CpsimError):
    """A scenario (or sweep) file that does not validate: file, key path, value, what is allowed."""


class ModelError(CpsimError):
    """A joint, body, site or camera name that the model lacks."""


class RenderError(CpsimError):
    """Rendering is not possible (no GL backend, bad camera, bad resolution)."""


class FitWarning(UserWarning):
    """A fitted policy reproduces its demo poorly on some DOF (``Policy.fit_error`` above
    ``cpsim.policy.FIT_WARN``): the message names the DOF and what to try instead."""
