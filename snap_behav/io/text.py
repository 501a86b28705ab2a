"""The one place text files are read and decoded, and YAML / JSON parsed safely.

:func:`read_text` reads a file as UTF-8 (a BOM is allowed) with a size cap and turns every failure
(undecodable bytes, a folder, a missing file) into one :class:`InputError` naming the file, the
line and the expected encoding. :func:`decode` does the same for bytes already read (a zip
member). :func:`parse_yaml` uses PyYAML's safe loader with aliases refused (no billion laughs);
:func:`parse_json` refuses too-deep nesting. Their errors are one line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from snap_behav.errors import InputError

#: Largest text file read (bytes): plans, tasks and mappings are far smaller.
MAX_TEXT_BYTES = 256 << 20
#: Deepest nesting accepted in a YAML or JSON document.
MAX_DEPTH = 64


def decode(data: bytes, source: object, what: str = "text",
           error: type[InputError] = InputError) -> str:
    """Decode ``data`` as UTF-8 (an optional BOM dropped); one-line error naming ``source``."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise error(f"byte {exc.start} (line {line}) is not valid UTF-8: expected {what} "
                         "encoded as UTF-8 (re-save the file as UTF-8)", source=source) from None


def read_text(path: str | Path, what: str = "text", max_bytes: int = MAX_TEXT_BYTES,
              error: type[InputError] = InputError) -> str:
    """Read a UTF-8 text file.

    Raises
    ------
    InputError
        The file is missing, a folder, unreadable, larger than ``max_bytes`` or not UTF-8.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise error(f"is a folder; expected a file ({what})", source=path)
        size = path.stat().st_size
        if size > max_bytes:
            raise error(f"is {size} bytes; expected {what} of at most {max_bytes} bytes",
                        source=path)
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"file not found (expected {what})", source=path) from None
    except OSError as exc:
        raise error(f"cannot be read: {exc.strerror or exc}", source=path) from None
    return decode(data, path, what, error)


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader (plain data only) that refuses aliases: no alias expansion at all."""

    def compose_node(self, parent, index):  # type: ignore[no-untyped-def]
        """Compose the next node as the safe loader does; an alias raises a ComposerError."""
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, "YAML aliases (*name) are not accepted; write the value out",
                event.start_mark)
        return super().compose_node(parent, index)


def _depth(value: Any, limit: int = MAX_DEPTH) -> int:
    depth, level = 0, [value]
    while level:
        depth += 1
        if depth > limit:
            return depth
        nxt: list[Any] = []
        for v in level:
            if isinstance(v, dict):
                nxt.extend(v.values())
            elif isinstance(v, list):
                nxt.extend(v)
        level = nxt
    return depth


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def _too_deep(error: type[InputError], source: object) -> InputError:
    return error(f"not accepted: nested deeper than {MAX_DEPTH} levels", source=source)


def _bounded(data: Any, error: type[InputError], source: object) -> Any:
    """``data``, or the error of a document nested deeper than :data:`MAX_DEPTH`."""
    if _depth(data) > MAX_DEPTH:
        raise _too_deep(error, source)
    return data


def parse_yaml(text: str, source: object, error: type[InputError] = InputError) -> Any:
    """Parse YAML safely (plain data, no aliases, bounded nesting); one-line errors."""
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        why = getattr(exc, "problem", None) or _one_line(exc)
        raise error(f"not valid YAML: {' '.join(str(why).split())}{where}",
                    source=source) from None
    except RecursionError:
        raise _too_deep(error, source) from None
    return _bounded(data, error, source)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: str, source: object, error: type[InputError] = InputError) -> Any:
    """Parse JSON (``NaN`` / ``Infinity`` refused, nesting bounded); one-line errors."""
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})",
                    source=source) from None
    except ValueError as exc:
        raise error(f"not valid JSON: {exc}", source=source) from None
    except RecursionError:
        raise _too_deep(error, source) from None
    return _bounded(data, error, source)


def load_document(path: str | Path, what: str = "a YAML or JSON file",
                  max_bytes: int = MAX_TEXT_BYTES, error: type[InputError] = InputError) -> Any:
    """Read and parse a YAML or JSON file (JSON by the ``.json`` / ``.geojson`` extension)."""
    path = Path(path)
    text = read_text(path, what, max_bytes, error)
    if path.suffix.lower() in (".json", ".geojson"):
        return parse_json(text, path, error)
    return parse_yaml(text, path, error)
