"""Feed corrections for a bend pin of radius R (notes-fabrication.md §1; docs/fabrication.md).

The bend program's lengths are sharp-corner lengths ℓₖ between intersection points. A real
bend wraps the wire around the pin, so each bend of angle θ becomes an arc of centreline
radius R, tangent to both straights:

- setback s(θ) = R·tan(θ/2): how far the arc's tangent points lie from the intersection point;
- arc a(θ) = R·θ: the wire length in the arc.

The straight actually left between bends k and k+1 is Lₖ = ℓₖ − s(θₖ) − s(θₖ₊₁). On a
fixed-mandrel pin bender the arc is formed from wire already fed past the mandrel, so the feed
before bend k+1 is Lₖ + a(θₖ₊₁) (derived, not sourced: calibrate on the machine). The feeds
then add up to the developed length ΣL + Σa, the wire length to cut. With R = 0 every
correction vanishes and the feeds equal the sharp-corner lengths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def setback(radius: float, angle: float) -> float:
    """Distance (m) from the intersection point to each tangent point of a bend of ``angle``."""
    return radius * math.tan(angle / 2.0)


def arc_length(radius: float, angle: float) -> float:
    """Wire length (m) in a bend of ``angle`` (rad) around a pin of ``radius`` (m)."""
    return radius * angle


def feed_lengths(straights: Sequence[float], angles: Sequence[float], radius: float) -> list[float]:
    """Feed (m) for each straight of a bend sequence.

    ``straights[k]`` is the sharp-corner length fed before bend k+1 and ``angles[k]`` that
    bend's angle; the last straight has no bend after it (its angle is ignored, pass 0).
    """
    feeds = []
    for k, length in enumerate(straights):
        before = angles[k - 1] if k > 0 else 0.0
        after = angles[k] if k < len(straights) - 1 else 0.0
        feeds.append(length - setback(radius, before) - setback(radius, after)
                     + arc_length(radius, after))
    return feeds
