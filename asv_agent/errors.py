"""Errors raised for bad input from outside (files, config, MAVLink).

Every input is validated at the edge. `InputError` carries the file, the field and the problem,
and the command-line entry point turns it into one line on stderr and exit status 2.
"""

from __future__ import annotations

EXIT_BAD_INPUT = 2


class InputError(Exception):
    """Bad input: names the source (a file path or a stream), the field and the problem."""

    def __init__(self, source: str, problem: str, field: str | None = None) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(self.message)

    @property
    def message(self) -> str:
        where = self.source if self.field is None else f"{self.source}: {self.field}"
        return f"{where}: {self.problem}"
