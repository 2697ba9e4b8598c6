"""Counts and lists in words: the one count rule of everything the package writes ('1 plane',
'2 planes'), for the manuscript, the figure captions, the error messages and the announcements.

Below every other module of the package (no imports): the leaves that write counts (errors,
parallel) use it too, and the workflow reads the figure captions while it builds its graph.
"""

from __future__ import annotations

from collections.abc import Iterable

_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def number_word(n: int) -> str:
    """A small count in words (the text's "two fakir planes"), larger ones in digits."""
    return _WORDS[n] if 0 <= n < len(_WORDS) else str(n)


def listing(items: Iterable[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def noun_for(n: float, noun: str, plural_noun: str | None = None) -> str:
    """The noun as a count of ``n`` takes it: singular for exactly one, else the plural (regular,
    's' added, unless ``plural_noun`` is given).  For a count written apart from its noun
    ('lines 3, 4', '1.5 degrees of freedom'); ``plural`` writes the two together."""
    return noun if n == 1 else plural_noun or noun + "s"


def plural(n: int, noun: str, plural_noun: str | None = None, *, in_words: bool = True) -> str:
    """A count with its noun, the one rule of the text: 'one plane', 'two planes', 'no planes';
    'one grain size', '14 runs' (``in_words=False``: the count in digits, '1 curve').  The plural
    is regular ('s' added) unless ``plural_noun`` is given ('1 series', '2 series')."""
    count = number_word(n) if in_words else str(n)
    return f"{count} {noun_for(n, noun, plural_noun)}"
