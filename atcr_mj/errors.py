"""User-facing errors. The CLI prints them as one line on stderr and exits with code 2."""

from __future__ import annotations


class ConfigError(ValueError):
    """Bad user input: names the field and the allowed values."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
