"""The base of every config section: strict pydantic models (unknown keys, NaN and inf are errors)."""

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from .text_checked import TextChecked

Metres = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class Section(BaseModel, metaclass=TextChecked):
    """A config section: each option declares its unit (in its description) and bounds where it is defined; no
    string holds a control character (:mod:`mobika_server.text`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)
