"""Stage 3's in-wire choice (``options.template_choice = "wire"``).

Retrieval ranks a slot's fabricable instances by their similarity to the generic template
(method.md §5): end displacements under transverse loads on a lone template. In the wire what
counts is how the pick behaves under the cables' pull, along the wire as well as across it,
which the score does not see: on the finger this choice ends at 2.3 mm where the retrieved
polygons end at 3.2 mm (before guides kept their place inside templates: coils in every slot,
retrieved nowhere, 3.1 mm against 4.9). So each slot may also take
the best-scoring instance of every other type, and a greedy sweep over the slots keeps, per
slot, the type whose wire starts with the lowest design objective (the others held). The start
objective predicts the refined one only roughly, so fabricable_tries keeps this try only where it
ends better than the retrieved one.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from typing import Any, Protocol


class Choice(Protocol):
    candidates: list[Any]  # instances (a .type each), best first; None: the straight T0
    index: int
    pinned: str | None


def best_of_each_type(found: Iterable[Any], accept: Callable[[Any], bool], skip: set[str]) -> list[Any]:
    """In score order, the first instance of each type not in ``skip`` (nor T0) that ``accept``s."""
    seen, out = set(skip) | {"T0"}, []
    for match in found:
        if match.type not in seen and accept(match):
            seen.add(match.type)
            out.append(match)
    return out


def buildable_end(choice: Choice) -> int:
    """Index of the straight T0 in a choice's candidates: the buildable ones come before it."""
    return choice.candidates.index(None) if None in choice.candidates else len(choice.candidates)


def sweep(choices: list[Choice], cost: Callable[[], float], cancel: threading.Event | None = None) -> None:
    """Slot by slot, set each unpinned choice to whichever first-of-its-type candidate (before
    T0) gives the lowest ``cost`` of the whole wire, the other slots as they stand."""
    best = cost()
    for choice in choices:
        if choice.pinned or choice.index >= buildable_end(choice):
            continue
        firsts: dict[str, int] = {}
        for k in range(buildable_end(choice)):
            firsts.setdefault(choice.candidates[k].type, k)
        kept = choice.index
        for k in firsts.values():
            if k == kept or (cancel is not None and cancel.is_set()):
                continue
            choice.index = k
            value = cost()
            if value < best:
                best, kept = value, k
        choice.index = kept
