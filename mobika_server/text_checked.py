"""The metaclass of every config section and request body: the text check on each field that can hold a string."""

from __future__ import annotations

import re
import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationInfo, field_validator

from .text import check_field

# Annotations whose validated value holds no string: numbers, booleans, None, the config's float aliases
# (config_base) and literals (the project's own values), alone or in a union.
_NUMERIC = frozenset({"float", "int", "bool", "None", "Metres", "Positive", "NonNegative"})
_LITERAL = re.compile(r"Literal\[[^\[\]]*\]")


def may_hold_text(annotation: Any) -> bool:
    """Whether a field so annotated (as written: a string under ``from __future__ import annotations``, else the
    type) may hold a string; True unless the annotation is one of the kinds above."""
    if isinstance(annotation, str):
        parts = [p.strip() for p in _LITERAL.sub("None", annotation).split("|")]
        return not all(p in _NUMERIC for p in parts)
    if annotation in (float, int, bool, None, type(None)):
        return False
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return False
    if origin is typing.Annotated:
        return may_hold_text(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return any(may_hold_text(a) for a in typing.get_args(annotation))
    return True


ModelMetaclass = type(BaseModel)  # pydantic's own metaclass, without importing it from its private module


def _text_is_text(cls: type, value: Any, info: ValidationInfo) -> Any:
    return check_field(cls, value, info)


class TextChecked(ModelMetaclass):
    """Gives each model class one after-validator, :func:`~mobika_server.text.check_field`, on its own fields that
    may hold text (a subclass inherits its bases'), run before the class's own validators. A wildcard validator on every field did the same work for the
    ~600 numeric and boolean fields as well, each built at start (~0.11 G instructions) and called per validation."""

    def __new__(mcs, name: str, bases: tuple[type, ...], namespace: dict[str, Any], **kwargs: Any) -> type:
        annotations = namespace.get("__annotations__", {})
        names = [k for k, a in annotations.items() if not k.startswith("_") and may_hold_text(a)]
        if names:
            check = field_validator(*names, mode="after", check_fields=False)(classmethod(_text_is_text))
            namespace = {f"_text_is_text__{name}": check, **namespace}  # first: before the class's own validators
        return super().__new__(mcs, name, bases, namespace, **kwargs)
