"""The approach planner's cost field (paper Fig. 3 b–f): every candidate cell with each cost term."""

from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Query

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..v1 import V1

router = APIRouter(prefix=V1 + "/approach", tags=["approach"])
PersonsRead = Annotated[Role, allow(Scope.PERSONS_READ)]


def _list(a: np.ndarray, digits: int) -> list[float | None]:
    return [None if not np.isfinite(v) else round(float(v), digits) for v in a]


@router.get("/plan", summary="Candidate cells around a tracked person with c_cm, c_path, c_dist, c_angle, c_vis, total")
async def get_plan(
    robot: RobotDep,
    _: PersonsRead,
    person_id: str = Query(..., min_length=1, max_length=64),
    mode: Literal["auto", "front", "sides"] = Query("auto"),
) -> dict[str, Any]:
    plan = robot.approach_plan(person_id, mode)
    goal = plan.goal
    return {
        "person_id": person_id,
        "person": {"x": plan.person.x, "y": plan.person.y, "theta": plan.person.theta},
        "posture": plan.posture,
        "goal": None if goal is None else {"x": goal.x, "y": goal.y, "theta": goal.theta},
        "reason": plan.reason,
        "relaxed": plan.relaxed,
        "resolution": robot.costmap.costmap.resolution,
        "candidates": plan.candidates,
        "reachable": plan.reachable,
        "visible": int(plan.visible.sum()),
        "cells": {
            "x": _list(plan.x, 3),
            "y": _list(plan.y, 3),
            "r": _list(plan.r, 3),
            "alpha": _list(plan.alpha, 4),
            "c_cm": _list(plan.c_cm, 4),
            "c_path": _list(plan.c_path, 4),
            "c_dist": _list(plan.c_dist, 4),
            "c_angle": _list(plan.c_angle, 4),
            "c_vis": [0 if v else 1 for v in plan.visible.tolist()],
            "total": _list(plan.total, 4),
        },
    }
