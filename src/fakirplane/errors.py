"""Errors meant for people: every problem of a file at once, with where, what and the fix."""

from __future__ import annotations

from dataclasses import dataclass

from .words import plural


@dataclass(frozen=True)
class Problem:
    """One problem of a file. ``column`` names a table's column (CSV), ``key`` a YAML key
    (dataset.yaml, the config): the message says which it is."""

    file: str
    message: str
    fix: str = ""
    line: int | None = None
    column: str | None = None
    key: str | None = None

    def render(self) -> str:
        where = self.file
        if self.line is not None:
            where += f", line {self.line}"
        if self.column is not None:
            where += f", column '{self.column}'"
        if self.key is not None:
            where += f", key '{self.key}'"
        text = f"  - {where}: {self.message}"
        if self.fix:
            text += f"\n    fix: {self.fix}"
        return text


MAX_SHOWN = 50  # a file with thousands of identical mistakes gets a readable message


class InputError(Exception):
    """Bad input: carries every problem found, rendered as one readable block.

    All problems are kept in ``problems``; the message shows the first MAX_SHOWN.
    """

    def __init__(self, problems: list[Problem], title: str = "invalid input"):
        self.problems = list(problems)
        self.title = title
        super().__init__(self.render())

    def render(self) -> str:
        n = len(self.problems)
        head = f"fakirplane: {self.title} ({plural(n, 'problem', in_words=False)}):"
        lines = [head, *(p.render() for p in self.problems[:MAX_SHOWN])]
        if n > MAX_SHOWN:
            lines.append(f"  ... and {n - MAX_SHOWN} more (the first {MAX_SHOWN} are shown)")
        return "\n".join(lines)
