"""Shoal's exceptions.

Every error Shoal raises on purpose is a :class:`ShoalError`. Its message is one
line that names the problem and what to do about it; only the command line
(``shoal.cli``) turns these into exit codes.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class ShoalError(Exception):
    """Base class of every error Shoal raises on purpose."""


class ScenarioError(ShoalError, ValueError):
    """A scenario (file, name or value) is missing, malformed or non-physical."""


class ParameterError(ShoalError, ValueError):
    """A model, controller or simulation parameter is out of its allowed range."""


class KinematicsError(ShoalError, ValueError):
    """The Euler-angle kinematics are singular (pitch near +-90 deg)."""


class DivergenceError(ShoalError, RuntimeError):
    """The integration produced NaN/inf or left the allowed state bound."""


class OutputError(ShoalError, OSError):
    """An output folder or file cannot be written."""


class EnvironmentProblem(ShoalError, RuntimeError):
    """The machine or the process's environment (a variable such as ``JAX_PLATFORMS``, the disk,
    an install) stops the command: neither the scenario nor Shoal is at fault."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def unknown_message(what: str, name, choices: Iterable[str]) -> str:
    """The one message for a name that is not among ``choices`` (every registry lookup uses it).

    ``"unknown vehicle model 'x' (did you mean 'y'?); known: a, b"``.
    """
    choices = [str(c) for c in choices]
    shown = repr(name) if len(repr(name)) <= 60 else repr(name)[:57] + "..."
    return f"unknown {what} {shown}{did_you_mean(name, choices)}; known: {', '.join(choices) or 'none'}"


#: Longest message :func:`one_line` returns (characters).
MESSAGE_LIMIT = 500


def one_line(message, limit: int = MESSAGE_LIMIT) -> str:
    """``message`` as one printable line of at most ``limit`` characters.

    Newlines, tabs, NUL and every other non-printable character are written as escapes
    (``\\n``, ``\\x00``), so a value echoed from a file cannot break the line or the terminal.
    A longer message keeps its beginning and its end (where the remedy and "(and N more
    problems)" are) and says how much was left out in between.
    """
    text = str(message)
    if not text.isprintable():
        text = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)
    if len(text) <= limit:
        return text
    tail = max(limit // 5, 20)
    head = max(limit - tail - len(f" ... ({len(text)} characters left out) ... "), 20)
    return f"{text[:head]} ... ({len(text) - head - tail} characters left out) ... {text[len(text) - tail :]}"


def short_repr(value, limit: int = 200) -> str:
    """``repr(value)``, cut to about ``limit`` characters (for echoing a user's value in a message)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[: limit - 30]}... ({len(text)} characters)"
