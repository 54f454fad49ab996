"""The library's typed errors: what a caller can catch, and what the command layer turns into exit codes.

Entry points: :class:`KiteExudynError` (base), :class:`InputError` (bad input: exit status 2 at the command
line) with :class:`ModelError` (a model file or parameter), :class:`FlightDataError` (a flight-data file) and
:class:`RunFolderError` (a run folder that cannot be written or read); the outcomes of a run that did not
succeed, each carrying the run's typed result as ``.result``: :class:`FlightDiverged`, :class:`PlanInfeasible`,
:class:`ChecksFailed` (exit status 1) and :class:`Interrupted` (exit status 130).

Runs return typed results whatever their outcome (a diverged flight still has its channels); a result's
``raise_for_status()`` raises the matching error for callers that prefer exceptions.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["KiteExudynError", "InputError", "ModelError", "FlightDataError", "RunFolderError", "RunFailed",
           "FlightDiverged", "PlanInfeasible", "ChecksFailed", "Interrupted", "raise_for_status",
           "read_document", "read_text", "parse_text"]


class KiteExudynError(Exception):
    """Base of every error the library raises on purpose."""


class InputError(KiteExudynError, ValueError):
    """Bad input: the message is one line naming what is wrong and what was expected."""


class ModelError(InputError):
    """A model file or parameter set is invalid; the message names field, expected and given.

    >>> from kite_exudyn import load_model
    >>> load_model().replace(wing__poisson_ratio=0.7)
    Traceback (most recent call last):
    ...
    kite_exudyn.errors.ModelError: wing.poisson_ratio: expected a value < 0.5, got 0.7
    """


class FlightDataError(InputError):
    """A flight-data file cannot be read, is not the expected structure, or lacks a field; the message names it."""


class RunFolderError(InputError):
    """A run folder (or the logs folder) cannot be written, or holds nothing that can be read."""


class RunFailed(KiteExudynError):
    """A run ended without success; ``result`` is its typed result (files are written)."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class FlightDiverged(RunFailed):
    """The flight stopped on a non-finite or runaway state, or the solver failed."""


class PlanInfeasible(RunFailed):
    """The planner found no plan that meets every constraint (or its solver failed)."""


class ChecksFailed(RunFailed):
    """A validation check did not pass."""


class Interrupted(RunFailed):
    """The run was interrupted (Ctrl-C or a stop request); what it had done is kept."""


def raise_for_status(result, status: str, message: str, failure: type = RunFailed):
    """``result`` when ``status`` is ``completed``; else raise :class:`Interrupted` (status ``interrupted``) or
    ``failure`` (any other status), each carrying ``result``. The one mapping behind every result's
    ``raise_for_status()``."""
    if status == "completed":
        return result
    if status == "interrupted":
        raise Interrupted(message or "interrupted", result)
    raise failure(f"{status}: {message}" if message else status, result)


def read_text(path, kind: str, error: type, label: str) -> str:
    """The UTF-8 text of the file at ``path``; one ``error`` line starting with ``label`` if it cannot be read or is
    not UTF-8 (then it is not valid ``kind``)."""
    try:
        return Path(path).read_bytes().decode("utf-8")
    except OSError as exc:
        raise error(f"{label}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise error(f"{label}: not valid {kind} ({exc})") from None


def parse_text(text: str, parse, kind: str, error: type, label: str):
    """``parse(text)`` (``json.loads``, ``tomllib.loads``); one ``error`` line starting with ``label`` if it is not
    valid ``kind``."""
    try:
        return parse(text)
    except ValueError as exc:        # json.JSONDecodeError and tomllib.TOMLDecodeError are ValueErrors
        raise error(f"{label}: not valid {kind} ({exc})") from None


def read_document(path, parse, kind: str, error: type, label: str | None = None):
    """``parse`` (``json.loads``, ``tomllib.loads``) of the text of the file at ``path``; a file that cannot be read
    or is not valid ``kind`` (its text not UTF-8 included) raises ``error`` in one line that starts with ``label``
    (default: the path). The one way an input file's read error is told."""
    label = str(Path(path)) if label is None else label
    return parse_text(read_text(path, kind, error, label), parse, kind, error, label)

