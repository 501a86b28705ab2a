"""The project's own exception types.

Every message names the file, the row or feature, the field and what was expected, so a user can
fix their input without reading a traceback. The CLI prints these as one line and exits with 1.
"""

from __future__ import annotations


class SnapBehavError(Exception):
    """Base class of every error this package raises on bad input or usage."""


def one_line(text: object) -> str:
    """``text`` with its line breaks (and the blanks around them) folded into single spaces."""
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _where(source: object | None, item: object | None, field: object | None) -> str:
    parts = []
    if source is not None:
        parts.append(str(source))
    if item is not None:
        parts.append(str(item))
    if field is not None:
        parts.append(f"field '{field}'")
    return ": ".join(parts)


class InputError(SnapBehavError):
    """Bad input: a file, row/feature and field that does not meet its expectation.

    Parameters
    ----------
    message
        What was expected and what was found.
    source
        The file (or other origin) of the bad input.
    item
        The row, line or feature (e.g. ``"row 12"``, ``"feature 3"``).
    field
        The column / property at fault.
    """

    def __init__(
        self,
        message: str,
        *,
        source: object | None = None,
        item: object | None = None,
        field: object | None = None,
    ) -> None:
        self.source = source
        self.item = item
        self.field = field
        # one line, whatever a library's message (pyarrow, trimesh, yaml) held: the CLI prints
        # errors as one line, and a refusal that spans several reads like a traceback
        message = one_line(message)
        self.detail = message
        where = one_line(_where(source, item, field))
        super().__init__(f"{where}: {message}" if where else message)


class LayoutError(InputError):
    """A floorplan or tasks file that cannot be used (bad geometry, unknown role, ...)."""


class SchemaError(InputError):
    """A table that does not match its schema in ``data/schemas``."""


class ValidationError(InputError):
    """A trajectory log sample that fails a validation check."""


class UsageError(SnapBehavError):
    """A command-line usage error (unknown layout, bad option value, ...)."""


class UnsafePathError(SnapBehavError):
    """A path built from data that would leave its output folder."""


class ConfigError(InputError, ValueError):
    """A setting of a configuration dataclass outside its range (raised by its
    ``__post_init__``; also a ``ValueError``, as such checks raised before).

    ``field`` names the setting (``"k"``, ``"cogmap.tau"``, ...); the CLI prints the message as
    one line, so a command only parses its options and leaves the checks to the dataclass.

    Examples
    --------
    >>> from snap_behav.errors import ConfigError
    >>> str(ConfigError("expected at least 1, got 0", field="episodes"))
    "field 'episodes': expected at least 1, got 0"
    """
