"""Words for people: counts with the right number of the noun, a guess at a misspelt name, and any text made
printable on one line."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """"1 box", "2 boxes", "0 movers": the count and its noun (``plural`` when adding an s is wrong)."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """"did you mean rna-paper? " when a known name is close to ``name`` (a typo, _ for -) or begins with it
    ("astar" for astar-oracle), else ""."""
    known, name = list(known), str(name)
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
    close += [k for k in known if name and k.startswith(name) and k not in close]
    return f"did you mean {' or '.join(close)}? " if close else ""


def printable(text: str, limit: int = 120) -> str:
    """``text`` for a one-line message: unprintable characters escaped (a newline as ``\\n``), shortened in the middle."""
    out = "".join(ch if ch.isprintable() else ch.encode("unicode_escape", "backslashreplace").decode("ascii") for ch in str(text))
    if len(out) > limit:
        head = (limit - 3) * 2 // 3
        out = out[:head] + "..." + out[len(out) - (limit - 3 - head):]
    return out
