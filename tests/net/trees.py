"""Walking and changing decoded msgpack trees (nested lists), for the decoder fuzz tests."""

from __future__ import annotations


def nodes(tree: object, path: tuple = ()) -> list[tuple]:
    """Paths of every node (lists and their items) of a msgpack tree, the root's ``()`` first."""
    out = [path]
    if isinstance(tree, list):
        for k, x in enumerate(tree):
            out += nodes(x, (*path, k))
    return out


def at(tree: object, path: tuple) -> object:
    """The node of ``tree`` at ``path``."""
    for k in path:
        tree = tree[k]  # type: ignore[index]
    return tree


def replaced(tree: object, path: tuple, value: object) -> object:
    """A copy of ``tree`` with the node at ``path`` replaced by ``value`` (the rest shared)."""
    if not path:
        return value
    copy = list(tree)  # type: ignore[arg-type]
    copy[path[0]] = replaced(copy[path[0]], path[1:], value)
    return copy
