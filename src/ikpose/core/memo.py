"""A memo of values derived from one skeleton (its limbs, its preferred bends), kept while
the skeleton lives; the skeleton's own ``_cache`` is its class's alone."""

from __future__ import annotations

import functools
import weakref

_MAX = 32


def per_skeleton(fn):
    """Decorate ``fn(skel)``: computed once per skeleton object (compared by identity; a
    dead skeleton's entry is never returned for a new one at the same address)."""
    store: dict[int, tuple] = {}

    @functools.wraps(fn)
    def wrapper(skel):
        hit = store.get(id(skel))
        if hit is not None and hit[0]() is skel:
            return hit[1]
        value = fn(skel)
        if len(store) >= _MAX:
            store.clear()
        store[id(skel)] = (weakref.ref(skel), value)
        return value

    return wrapper
