"""Route building made cheaper changes nothing FastAPI reads: dependency signatures, the refusal of v1 models."""

from __future__ import annotations

import copy
import types
import warnings

import pytest
from conftest import write_sim_config
from fastapi import APIRouter
from fastapi.dependencies.utils import get_typed_signature
from fastapi.exceptions import PydanticV1NotSupportedError

import mobika_server.api.v1  # noqa: F401  (the FastAPI check every router gets)
from mobika_server.api.app import create_app
from mobika_server.config import load_config


def _as_written(call):
    """``call`` without the signature ``deps.evaluated`` gave it: its annotations as strings again."""
    if isinstance(call, types.FunctionType):
        clone = types.FunctionType(call.__code__, call.__globals__, call.__name__, call.__defaults__, call.__closure__)
        clone.__annotations__ = dict(call.__annotations__)
        clone.__kwdefaults__ = call.__kwdefaults__
        return clone
    clone = copy.copy(call)
    del clone.__dict__["__signature__"]
    return clone


def _dependencies(dependant):
    for sub in dependant.dependencies:
        yield sub.call
        yield from _dependencies(sub)


def _params(call) -> list[tuple]:
    return [(p.name, p.kind, p.default, p.annotation) for p in get_typed_signature(call).parameters.values()]


def test_every_dependency_given_its_signature_once_reads_as_fastapi_evaluates_it(tmp_path):
    app = create_app(load_config(write_sim_config(tmp_path)))
    calls = {id(c): c for r in app.routes if hasattr(r, "dependant") for c in _dependencies(r.dependant)}
    evaluated = [c for c in calls.values() if "__signature__" in getattr(c, "__dict__", {})]
    assert {getattr(c, "__qualname__", "") for c in evaluated} >= {"get_robot", "get_principal", "allow.<locals>.check",
                                                                     "component.<locals>.get"}
    for call in evaluated:
        assert _params(call) == _params(_as_written(call)), call


def test_a_pydantic_v1_model_is_still_refused_in_a_route_once_pydantic_v1_is_loaded():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from pydantic import v1

    class Old(v1.BaseModel):
        x: int

    router = APIRouter()
    with pytest.raises(PydanticV1NotSupportedError):
        router.get("/old", response_model=Old)(lambda: None)
