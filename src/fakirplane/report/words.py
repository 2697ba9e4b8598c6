"""Counts and lists in words, as the manuscript and the figure captions write them.

Light on purpose (no imports): the workflow reads the figure captions while it builds its graph.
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


def plural(n: int, noun: str, plural_noun: str | None = None, *, in_words: bool = True) -> str:
    """A count with its noun, the one rule of the text: 'one plane', 'two planes', 'no planes';
    'one grain size', '14 runs' (``in_words=False``: the count in digits, '1 curve').  The plural
    is regular ('s' added) unless ``plural_noun`` is given ('1 series', '2 series')."""
    count = number_word(n) if in_words else str(n)
    return f"{count} {noun if n == 1 else plural_noun or noun + 's'}"
