"""The documentation of a settings dataclass, read from the attribute docstrings of its fields.

The dataclass is the one place a setting is described: its ROS parameter descriptor, the params
file shipped in ``config/`` and the docs all take the text from here.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import textwrap


@functools.lru_cache(maxsize=None)
def field_docs(cls: type) -> dict[str, str]:
    """``{field name: its docstring, on one line}`` of a dataclass (empty text where there is none),
    its own fields and those of the dataclasses it derives from."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        body = tree.body[0].body
        for node, after in zip(body, body[1:] + [None]):
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                text = ""
                if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str):
                    text = " ".join(after.value.value.split())
                docs[node.target.id] = text
    return {f.name: docs.get(f.name, "") for f in dataclasses.fields(cls)}
