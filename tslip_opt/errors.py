"""Exception hierarchy: the CLI maps each to an exit code and one line of text."""


class TslipError(Exception):
    """Base error of tslip-opt."""

    exit_code = 1


class SpecError(TslipError, ValueError):
    """A problem or sweep file is invalid: the message names the key path, the value and what is
    allowed."""

    exit_code = 2


class UsageError(TslipError):
    """The command cannot run as asked in this installation (e.g. an optional extra is missing)."""

    exit_code = 2

