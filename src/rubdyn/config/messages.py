"""A pydantic validation error as one clear line: the offending field, its value and the allowed range.

`format_error` reads the location pydantic reports against the models it
came from (a `SchemaTree`: the root model and the tagged forms of its unions),
so a message names the TOML key, lists the keys a table allows and gives a
number's bounds. `rubdyn.config.schema` binds it to the `Config` schema
(``_format_error``).
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from rubdyn.errors import shown


@dataclass(frozen=True)
class SchemaTree:
    """The models a validation error's location is read against.

    ``root``: the model validated; ``tagged``: for each tag of a tagged union
    the model it selects and whether it holds that model by name (a table of
    ``[NAME]`` tables).
    """

    root: type[BaseModel]
    tagged: dict[str, tuple[type[BaseModel], bool]]


def format_error(exc: ValidationError, tree: SchemaTree, source: str | None = None, prefix: str | None = None) -> str:
    """One line naming the first offending field, its value (cut to a few dozen characters) and the allowed range."""
    err = exc.errors()[0]
    full_loc = tuple(err["loc"])
    # pydantic names the branches of a union in the location ("list[float]"); they are not fields
    parts = [str(part) for part in full_loc if not isinstance(part, int) and "[" not in str(part)]
    # the location with the tags of tagged unions, which `_walk` follows
    tagged = [str(part) for part in full_loc if not isinstance(part, int)]
    if prefix:
        parts.insert(0, prefix)
        tagged.insert(0, prefix)
    loc = ".".join(parts) or "value"
    last = full_loc[-1] if full_loc else None
    kind = err["type"]
    value = shown(err.get("input"))
    if kind == "value_error":
        msg = str(err["msg"]).removeprefix("Value error, ")
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        msg = f"{loc} = {value}: must be a table of keys"
        allowed = _allowed_keys(tuple(tagged[1:] if prefix else tagged), tree)
        if allowed:
            msg += f" (allowed: {', '.join(allowed)})"
    elif kind.startswith("tuple") or (isinstance(last, int) and kind != "extra_forbidden" and _is_pair(full_loc, tree)):
        msg = f"{loc}: must be a pair [x, y] of finite numbers"
    elif isinstance(last, int) and kind != "extra_forbidden":
        msg = f"{loc}[{last}] = {value}: {err['msg']}"
    elif kind == "extra_forbidden":
        msg = f"unknown key '{shown(loc)[1:-1]}'"
        allowed = _allowed_keys(tuple(tagged[:-1]), tree)
        if allowed:
            msg += f" (allowed: {', '.join(allowed)})"
    elif kind == "missing":
        msg = f"missing required key '{loc}'"
    else:
        msg = f"{loc} = {value}: {bounds(full_loc, prefix, tree) or err['msg']}"
    more = len(exc.errors()) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''})"
    return f"{source}: {msg}" if source else msg


def submodel(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The model a field's annotation holds, and whether it holds it by name (``dict[str, Model]``)."""
    leaves = [annotation]
    models: list[type[BaseModel]] = []
    keyed: list[type[BaseModel]] = []
    while leaves:
        ann = leaves.pop(0)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            models.append(ann)
        elif typing.get_origin(ann) is dict:
            inner, _ = submodel(typing.get_args(ann)[1])
            if inner is not None:
                keyed.append(inner)
        elif typing.get_origin(ann) is typing.Annotated:
            leaves.append(typing.get_args(ann)[0])
        else:
            leaves.extend(a for a in typing.get_args(ann) if not isinstance(a, (str, int, float)))
    if models:
        return models[0], False
    return (keyed[0], True) if keyed else (None, False)


def _walk(parts: list[str], tree: SchemaTree) -> tuple[Any, type[BaseModel] | None, bool] | None:
    """The field at the dotted location ``parts`` of the tree's root, the model it holds and whether by name.

    Names of ``[node.NAME]``-like tables and the tags of ``[contact]``'s two
    forms are stepped over; None if the location leaves the schema.
    """
    tagged = tree.tagged
    model: type[BaseModel] | None = tree.root
    keyed = False
    field = None
    for part in parts:
        if part in tagged:
            model, keyed = tagged[part]
            continue
        if "[" in part:  # a branch of an untagged union ("list[float]")
            continue
        if keyed:
            keyed = False
            continue
        if model is None:
            return None
        field = model.model_fields.get(part)
        if field is None:
            return None
        model, keyed = submodel(field.annotation)
    return field, model, keyed


def bounds(loc: tuple, prefix: str | None, tree: SchemaTree) -> str | None:
    """``must be >= a and <= b`` for a bounded number of the tree's root at ``loc``, else None."""
    parts = [str(p) for p in loc if not isinstance(p, int)]
    if prefix:
        parts.insert(0, prefix)
    found = _walk(parts, tree)
    if found is None or found[0] is None:
        return None
    field = found[0]
    words = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    # an optional bounded number (``Mass | None``) keeps its bounds on the union's member
    metadata = list(field.metadata)
    for arg in getattr(field.annotation, "__args__", ()):
        for m in getattr(arg, "__metadata__", ()):
            metadata.extend(getattr(m, "metadata", [m]))
    limits = [f"{words[name]} {_number(getattr(m, name))}" for m in metadata for name in words if hasattr(m, name)]
    if not limits:
        return None
    kind = "an integer" if field.annotation is int else "a finite number"
    return f"must be {kind} {' and '.join(limits)}"


def _number(bound: float) -> str:
    """A bound as a message says it: integers in full, floats short (``1e-06``)."""
    return str(bound) if isinstance(bound, int) else f"{bound:g}"


def _is_pair(loc: tuple, tree: SchemaTree) -> bool:
    """Whether the field at ``loc`` (ending in an element index) is an ``[x, y]`` pair of the tree's root."""
    found = _walk([str(p) for p in loc if not isinstance(p, int)], tree)
    if found is None or found[0] is None or found[1] is not None:
        return False
    ann = found[0].annotation
    return getattr(ann, "__origin__", None) is tuple or tuple in getattr(ann, "__args__", ())


def _allowed_keys(loc: tuple, tree: SchemaTree) -> list[str]:
    """The keys the table at ``loc`` allows (none if it is not a table of the schema, or a table of names)."""
    found = _walk([str(p) for p in loc], tree)
    if found is None or found[1] is None or found[2]:
        return []
    return list(found[1].model_fields)
