"""Where headers and keys are in a suite's TOML text, for problems that name their line.

tomllib reports no positions; :class:`TomlLines` finds them with a light scan of the text.
"""

from __future__ import annotations

import bisect
import re
from collections.abc import Mapping
from typing import Any


def entry_name(entry: Any) -> str | None:
    """The name of a section entry given as ``"name"`` or as a table, if it has one."""
    name = entry.get("name") if isinstance(entry, Mapping) else entry
    return name if isinstance(name, str) and name else None


# A table header `[name]` / `[[name]]` (bare names only) and the start of a `key =` line.
HEADER = re.compile(r"\s*(\[\[?)\s*([A-Za-z0-9_.-]+)\s*\]\]?\s*$")
KEY = re.compile(r"""\s*(?:([A-Za-z0-9_-]+)|"([^"]*)"|'([^']*)')\s*=""")
STRING = re.compile(r""""(?:[^"\\]|\\.)*"|'[^']*'""")


class TomlLines:
    """Where headers and keys are in the suite text: tomllib reports no positions.

    A light scan, not a TOML parser: strings and comments are blanked so that brackets inside
    them do not count, and lines inside a multi-line array are neither headers nor keys.
    """

    def __init__(self, text: str | None):
        self.text = text or ""
        self.starts: list[int] = []  # offset of each line
        self.headers: list[tuple[int, str, bool]] = []  # (line, name, is an array of tables)
        self.keys: list[tuple[int, str, int]] = []  # (line, key, index of its header or -1)
        depth, offset = 0, 0
        for number, line in enumerate(self.text.split("\n"), start=1):
            self.starts.append(offset)
            offset += len(line) + 1
            code = STRING.sub('""', line).split("#", 1)[0]
            if depth == 0:
                header = HEADER.match(code)
                if header:
                    self.headers.append((number, header[2], header[1] == "[["))
                    continue
                key = KEY.match(line)
                if key:
                    self.keys.append(
                        (
                            number,
                            next(k for k in key.groups() if k is not None),
                            len(self.headers) - 1,
                        )
                    )
            depth = max(0, depth + code.count("[") - code.count("]"))

    def table_header(self, name: str) -> int:
        """Index of the ``[name]`` header (-1, the top level, when absent)."""
        return next(
            (i for i, (_, n, array) in enumerate(self.headers) if n == name and not array), -1
        )

    def table_line(self, name: str) -> int | None:
        """Line of the first ``[name]`` or ``[[name]]`` header."""
        return next((line for line, n, _ in self.headers if n == name), None)

    def key_line(self, key: str, header: int) -> int | None:
        """Line of ``key =`` under header number ``header`` (-1: before the first header)."""
        return next((line for line, k, h in self.keys if k == key and h == header), None)

    def places(
        self, section: str, entries: Any, header: int, tables: bool = True
    ) -> list[tuple[int | None, int | None]]:
        """Where each entry of a section is: (line, index of its header or None), for every entry.

        Entries are ``[[section]]`` tables (when ``tables``) or the items of an array
        ``section = [...]`` under ``header``, found by their quoted names in order.
        """
        if tables:
            positions = [
                i for i, (_, n, array) in enumerate(self.headers) if n == section and array
            ]
            if len(positions) == len(entries):
                return [(self.headers[i][0], i) for i in positions]
        start = self.key_line(section, header)
        if start is None:
            return [(None, None)] * len(entries)
        places: list[tuple[int | None, int | None]] = []
        cursor = self.starts[start - 1]
        for entry in entries:
            name = entry_name(entry)
            found = (
                [
                    offset
                    for offset in (self.text.find(q + name + q, cursor) for q in "\"'")
                    if offset >= 0
                ]
                if name
                else []
            )
            if found:
                cursor = min(found) + 1
                places.append((bisect.bisect_right(self.starts, cursor - 1), None))
            else:
                places.append((start, None))
        return places
