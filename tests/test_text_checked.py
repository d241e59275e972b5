"""The text check is on every field of every config section and request body that can hold a string (text_checked)."""

import collections.abc
import enum
import types
import typing
from typing import Annotated, Any, Literal

import pytest
from pydantic import BaseModel, ValidationError

import mobika_server.api.app
import mobika_server.cli  # noqa: F401  (every section and body defined)
from mobika_server.api.schemas import Strict
from mobika_server.config_base import Positive, Section
from mobika_server.text_checked import may_hold_text

CONTAINERS = (list, tuple, set, frozenset, dict, typing.Union, types.UnionType, collections.abc.Sequence,
              collections.abc.Mapping)


def reaches_text(tp: Any) -> bool:
    """Whether a value of the resolved type ``tp`` can carry a string the check looks at (nested containers
    included; a nested model checks its own fields, literals and enums are the project's own values)."""
    if tp in (str, Any, object):
        return True
    if isinstance(tp, type) and issubclass(tp, BaseModel | enum.Enum):
        return False
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return reaches_text(typing.get_args(tp)[0])
    if origin in CONTAINERS:
        return any(reaches_text(a) for a in typing.get_args(tp) if a is not Ellipsis)
    return False


def models() -> list[type[BaseModel]]:
    out, todo = [], [Section, Strict]
    while todo:
        cls = todo.pop()
        out.append(cls)
        todo.extend(cls.__subclasses__())
    return out


def checked(cls: type[BaseModel]) -> set[str]:
    validators = cls.__pydantic_decorators__.field_validators.values()
    return {name for v in validators for name in v.info.fields} & set(cls.model_fields)


def test_every_field_that_can_hold_text_of_every_section_and_body_is_checked() -> None:
    seen, missing = 0, []
    for cls in models():
        for name, field in cls.model_fields.items():
            if reaches_text(field.annotation):
                seen += 1
                if name not in checked(cls):
                    missing.append(f"{cls.__module__}.{cls.__qualname__}.{name}: {field.annotation}")
    assert seen > 150 and not missing, missing


class Reach(Section):
    name: str = "a"
    speed: Positive = 1.0
    mode: Literal["fast", "slow"] = "fast"
    limits: dict[str, float] = {}


class Deeper(Reach):
    label: str | None = None
    count: int = 0


def test_a_section_refuses_control_characters_where_text_can_be_and_checks_no_number() -> None:
    assert checked(Reach) == {"name", "limits"} and checked(Deeper) == {"name", "limits", "label"}
    for bad in ({"name": "a\x1bb"}, {"limits": {"x\ny": 1.0}}, {"label": "\u202e"}):
        with pytest.raises(ValidationError, match="control character"):
            Deeper.model_validate(bad)
    assert Deeper.model_validate({"name": "b", "speed": 2.0, "count": 3, "label": "c"}).count == 3


@pytest.mark.parametrize(("annotation", "text"), [
    ("float", False), ("int | None", False), ("Literal['a', 'b'] | None", False), ("NonNegative", False),
    ("str", True), ("list[str]", True), ("dict[str, float]", True), ("PoseBody | None", True),
    ("Annotated[float, Field(ge=0)]", True), (float, False), (bool | None, False), (Literal["x"], False),
    (str | None, True), (list[int], True),
])
def test_which_annotations_may_hold_text(annotation: Any, text: bool) -> None:
    assert may_hold_text(annotation) is text
