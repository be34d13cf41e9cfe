"""Reading the YAML files users write (topic maps, convert specs and geometry files).

:func:`load_yaml` is ``yaml.safe_load`` with two refusals, each a ``yaml.YAMLError`` (with the
line where PyYAML knows it) that the callers already render as one line naming the file:

- a key given twice in one mapping (PyYAML keeps the last one without a word: the first
  entry of a stream, say, silently gone);
- a document that expands to more than :data:`MAX_VALUES` values through aliases (``&a``,
  ``*a``): nine lines of aliases repeating aliases make 10^9 values, which PyYAML builds as
  shared references in no time and which every walk over them (a JSON Schema check, an
  error message quoting a value) then takes hours for. Counted on the composed nodes,
  once per node (memoised), so a file is never expanded to count it.
"""

from __future__ import annotations

from typing import Any

import yaml

MAX_VALUES = 100_000  # scalars, sequences and mappings after aliases are expanded


class UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that refuses duplicated mapping keys (PyYAML keeps the last)."""


def _construct_mapping(loader: UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False
                       ) -> dict[Any, Any]:
    mapping: dict[Any, Any] = {}
    loader.flatten_mapping(node)
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)  # type: ignore[no-untyped-call]
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, "a mapping key must be a plain value", key_node.start_mark) from None
        if key in mapping:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicated key {key!r}", key_node.start_mark)
        mapping[key] = loader.construct_object(value_node, deep=deep)  # type: ignore[no-untyped-call]
    return mapping


UniqueKeyLoader.add_constructor(  # type: ignore[no-untyped-call]
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def expanded_size(node: yaml.Node, memo: dict[int, int] | None = None) -> int:
    """How many nodes ``node`` stands for once every alias is expanded (each distinct node
    counted once per place it appears, computed once per node)."""
    memo = {} if memo is None else memo
    key = id(node)
    if key in memo:
        return memo[key]
    memo[key] = 1  # a node inside itself (a recursive alias) counts once
    if isinstance(node, yaml.SequenceNode):
        size = 1 + sum(expanded_size(child, memo) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        size = 1 + sum(expanded_size(k, memo) + expanded_size(v, memo) for k, v in node.value)
    else:
        size = 1
    memo[key] = size
    return size


def yaml_problem(exc: BaseException) -> str:
    """A YAML error in one line: its problem and, when PyYAML knows it, where
    (``duplicated key 'streams' (line 12, column 1)``)."""
    problem = getattr(exc, "problem", None) or (str(exc).splitlines() or [""])[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    return " ".join(str(problem).split()) + where


def load_yaml(text: str) -> Any:
    """The one YAML document in ``text`` as Python values (None when empty); raises
    ``yaml.YAMLError`` for bad YAML, a duplicated key or a document expanding beyond
    :data:`MAX_VALUES` values, ``RecursionError`` for one nested too deeply."""
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()  # type: ignore[no-untyped-call]
        if node is None:
            return None
        size = expanded_size(node)
        if size > MAX_VALUES:
            raise yaml.YAMLError(
                f"its aliases expand it to {size:.3g} values (more than {MAX_VALUES}: aliases "
                "repeating aliases, a YAML bomb?); write the values out")
        return loader.construct_document(node)  # type: ignore[no-untyped-call]
    finally:
        loader.dispose()  # type: ignore[no-untyped-call]
