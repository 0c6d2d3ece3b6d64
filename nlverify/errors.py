"""The one exception users see: a spec (or usage) problem, located and explained.

Verdicts are data (see ``nlverify.results``); only input that cannot be processed raises,
and it raises ``SpecError`` so the CLI can print one clear line and exit 2.
"""

from __future__ import annotations

__all__ = ["SpecError"]


class SpecError(Exception):
    """A spec that cannot be processed: where (file, key path, line), what, and what to try."""

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        key: str | None = None,
        line: int | None = None,
        suggestion: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key
        self.line = line
        self.suggestion = suggestion

    def located(self, *, file: str | None = None, key: str | None = None, line: int | None = None) -> "SpecError":
        """Fill in location facts that the raiser did not know; known ones are kept."""
        return SpecError(
            self.message,
            file=self.file or file,
            key=self.key or key,
            line=self.line or line,
            suggestion=self.suggestion,
        )

    def __str__(self) -> str:
        where = ""
        if self.file:
            where = self.file + (f":{self.line}" if self.line else "") + ": "
        elif self.line:
            where = f"line {self.line}: "
        key = f"{self.key}: " if self.key else ""
        message = self.message
        if self.suggestion:
            message = message.rstrip() + ("" if message.rstrip()[-1:] in ".?!" else ".") + " " + self.suggestion
        return f"{where}{key}{message}"
