"""Set values in a YAML text and keep everything else: comments, order,
flow or block style, the other scalars' spelling (``fmcc identify --write``).

Each edit is a path (mapping keys and list indices) and a number. A scalar
that exists is replaced where it is written; a key that does not is added
to its mapping (``, key: value`` before a flow mapping's ``}``, or a line at
the block mapping's indentation after its last entry); a missing mapping on
the way is added as a flow mapping holding the rest of the path. Only
PyYAML's composer reads the text: nothing is evaluated.
"""

from __future__ import annotations

import yaml

from fmcc.errors import SpecPath


def _number(value: float) -> str:
    """Six significant digits, always read back as a float."""
    text = f"{value:.6g}"
    return text if any(c in text for c in ".en") else text + ".0"


def _flow(tree) -> str:
    """A number, or ``{a: 1.0, b: {c: 2.0}}`` for a tree of them."""
    if not isinstance(tree, dict):
        return _number(tree)
    return "{" + ", ".join(f"{key}: {_flow(value)}" for key, value in tree.items()) + "}"


def _find(node, key):
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.value == key:
                return value_node
        return None
    if isinstance(node, yaml.SequenceNode) and isinstance(key, int) and 0 <= key < len(node.value):
        return node.value[key]
    return None


def _insertion(text: str, mapping: yaml.MappingNode, entries: dict) -> tuple[int, str]:
    """Where and what to insert for the new ``entries`` of ``mapping``."""
    if mapping.flow_style:
        close = text.rindex("}", 0, mapping.end_mark.index)
        items = [f"{key}: {_flow(value)}" for key, value in entries.items()]
        return close, (", " if mapping.value else "") + ", ".join(items)
    last = mapping.value[-1][1]
    end = text.find("\n", max(last.end_mark.index - 1, 0))
    end = len(text) if end < 0 else end
    indent = " " * mapping.value[0][0].start_mark.column
    return end, "".join(f"\n{indent}{key}: {_flow(value)}" for key, value in entries.items())


def _changes(text: str, node, tree: dict, path: tuple, changes: list) -> None:
    missing = {}
    for key, subtree in tree.items():
        child = _find(node, key)
        if child is None:
            if not isinstance(node, yaml.MappingNode):
                raise KeyError(f"{path + (key,)}: no such entry")
            missing[key] = subtree
        elif isinstance(subtree, dict):
            _changes(text, child, subtree, path + (key,), changes)
        elif isinstance(child, yaml.ScalarNode):
            changes.append((child.start_mark.index, child.end_mark.index, _number(subtree)))
        else:
            raise KeyError(f"{path + (key,)}: not a scalar")
    if missing:
        at, inserted = _insertion(text, node, missing)
        changes.append((at, at, inserted))


def set_values(text: str, edits: dict[SpecPath, float]) -> str:
    """``text`` with each path set to its number."""
    tree: dict = {}
    for path, value in edits.items():
        branch = tree
        for key in path[:-1]:
            branch = branch.setdefault(key, {})
        branch[path[-1]] = value
    changes: list[tuple[int, int, str]] = []
    _changes(text, yaml.compose(text, Loader=yaml.SafeLoader), tree, (), changes)
    for start, end, new in sorted(changes, reverse=True):
        text = text[:start] + new + text[end:]
    return text
