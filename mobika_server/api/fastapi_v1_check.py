"""FastAPI's check that no route field is a pydantic v1 model, without importing pydantic.v1 to make it.

FastAPI 0.168 imports ``pydantic.v1`` (~0.04 s of CPU) at the first field of the first route only to refuse v1
models; while ``pydantic.v1`` has not been imported no class can derive from its ``BaseModel``, so the answer is
"no" without it, and FastAPI's own check runs as before once anything has imported it.
"""

from __future__ import annotations

import sys
from typing import Any

from fastapi import utils

_fastapi_check = getattr(utils, "annotation_is_pydantic_v1", None)  # absent from older FastAPI: nothing to do


def annotation_is_pydantic_v1(annotation: Any) -> bool:
    return "pydantic.v1" in sys.modules and _fastapi_check(annotation)


if _fastapi_check is not None:
    utils.annotation_is_pydantic_v1 = annotation_is_pydantic_v1
