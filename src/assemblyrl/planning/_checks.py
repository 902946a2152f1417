"""Validation of sequencing problems: ids, precedence and block-to-slot matchings.

Each check returns an error message (or None) and the problem raises it, so this module
depends on nothing else in the package.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence


def duplicates_message(kind: str, ids: Sequence[str]) -> str | None:
    """A message naming repeated or missing ids, or None."""
    if not ids:
        return f"a sequencing problem needs at least one {kind}"
    repeated = sorted(i for i, n in Counter(ids).items() if n > 1)
    if repeated:
        return f"{kind} ids must be unique; repeated: {', '.join(repeated)}"
    return None


def ids_message(
    blocks: Sequence[str], slots: Sequence[str], compatible: Iterable[tuple[str, str]], home: str
) -> str | None:
    """A message for duplicate ids, a slot named like home, or unknown compatible pairs."""
    message = duplicates_message("block", blocks) or duplicates_message("slot", slots)
    if message:
        return message
    if home in slots:
        return f"{home!r} is reserved for the arm's home location; rename that slot"
    block_set, slot_set = set(blocks), set(slots)
    for block, slot in sorted(compatible):
        if block not in block_set or slot not in slot_set:
            return f"compatible pair ({block!r}, {slot!r}) names an unknown block or slot"
    return None


def normalise_predecessors(
    slots: Sequence[str], predecessors: Mapping[str, Iterable[str]]
) -> tuple[dict[str, frozenset[str]], str | None]:
    """Every slot's predecessor set, and a message for unknown slots or a cycle (or None)."""
    slot_set = set(slots)
    preds = {s: frozenset(predecessors.get(s, ())) for s in slots}
    for slot, before in predecessors.items():
        unknown = sorted((set(before) | {slot}) - slot_set)
        if unknown:
            return preds, f"predecessors of slot {slot!r} name unknown slots: {', '.join(unknown)}"
    cycle = _cycle_slot(slots, preds)
    if cycle is not None:
        return preds, f"slot {cycle!r} is in a precedence cycle, so it can never be filled"
    return preds, None


def _cycle_slot(slots: Sequence[str], preds: Mapping[str, frozenset[str]]) -> str | None:
    done: set[str] = set()
    remaining = list(slots)
    while remaining:
        ready = [s for s in remaining if preds[s] <= done]
        if not ready:
            return remaining[0]
        done.update(ready)
        remaining = [s for s in remaining if s not in done]
    return None


def unmatched_slot(
    fits: Sequence[Sequence[bool]], slots: Iterable[int], blocks: Iterable[int]
) -> int | None:
    """A slot left without a block by a maximum matching of `slots` to `blocks`, or None.

    Args:
        fits: fits[block][slot] is True when the block may go into the slot.
        slots: slot indices to match.
        blocks: block indices available.

    Returns:
        None when every slot can get its own compatible block (Kuhn's augmenting paths).
    """
    block_list = list(blocks)
    owner: dict[int, int] = {}

    def augment(slot: int, seen: set[int]) -> bool:
        for block in block_list:
            if fits[block][slot] and block not in seen:
                seen.add(block)
                if block not in owner or augment(owner[block], seen):
                    owner[block] = slot
                    return True
        return False

    for slot in slots:
        if not augment(slot, set()):
            return slot
    return None


def is_class_complete(fits: Sequence[Sequence[bool]]) -> bool:
    """Whether blocks with overlapping slot sets always have equal slot sets.

    Then compatibility is a disjoint union of complete bipartite classes (blocks of one size
    and the slots of that size), any legal step keeps a perfect matching, and feasibility
    needs no matching check.
    """
    classes = {tuple(row) for row in fits}
    rows = list(classes)
    for i, a in enumerate(rows):
        for b in rows[i + 1 :]:
            if any(x and y for x, y in zip(a, b, strict=True)):
                return False
    return True
