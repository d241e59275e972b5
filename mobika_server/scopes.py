"""Scopes: what a token may do. Every route, WebSocket topic and task type names the scope it needs; a role is a
named set of scopes; an app token carries the scopes staff granted it."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from .auth import Role


class Scope(StrEnum):
    ROBOT_READ = "robot:read"  # status, localization, tasks, autonomy status, the state and events topics
    MAP_READ = "map:read"  # map, costmap, locations, mapping status, keep-out zones, scans
    MAP_WRITE = "map:write"  # locations, mapping, keep-out zones
    PERSONS_READ = "persons:read"  # tracked persons, the approach cost field
    PERSONS_REPORT = "persons:report"  # post detections (the person detector)
    TASKS_WRITE = "tasks:write"  # start and cancel motion tasks
    DRIVE_TELEOP = "drive:teleop"  # drive by hand (deadman)
    AXIS_MOVE = "axis:move"  # move or home the tablet axis
    LOCALIZATION_WRITE = "localization:write"  # declare the robot's pose
    ESTOP_TRIGGER = "estop:trigger"  # latch the e-stop
    ESTOP_RELEASE = "estop:release"  # release the e-stop (staff only)
    PLAN_READ = "plan:read"  # the day's plan, scheduled jobs
    PLAN_WRITE = "plan:write"  # schedule and delete jobs, the autonomy topic
    RESIDENTS_DIRECTORY = "residents:directory"  # residents' id, name, room and language only
    RESIDENTS_READ = "residents:read"  # residents' whole records, contacts' photos, the residents topic
    RESIDENTS_WRITE = "residents:write"
    REMINDERS_READ = "reminders:read"
    REMINDERS_WRITE = "reminders:write"
    REMINDERS_ANSWER = "reminders:answer"  # confirm, snooze or decline an occurrence; the reminders topic
    ALERTS_READ = "alerts:read"  # alerts, webhook deliveries, the alerts topic
    ALERTS_ACK = "alerts:ack"  # acknowledge and resolve alerts
    ALERTS_ADMIN = "alerts:admin"  # alert targets, webhook endpoints, replays (staff only)
    EMERGENCIES_READ = "emergencies:read"
    EMERGENCIES_REPORT = "emergencies:report"
    EMERGENCIES_ANSWER = "emergencies:answer"  # the resident's answer to "do you need help?"
    EMERGENCIES_MANAGE = "emergencies:manage"  # staff on site, resolved
    SERVICES_READ = "services:read"  # the care services' history
    SERVICES_REQUEST = "services:request"  # "take me to", answering a service task; the services topic
    TABLET_DISPLAY = "tablet:display"  # show an activity on the tablet
    TABLET_HOME = "tablet:home"  # the kiosk's home screen data
    TABLET_KIOSK = "tablet:kiosk"  # the kiosk's own heartbeat (the tablet only)
    TABLETS_ADMIN = "tablets:admin"  # pairing, paired tablets, the activity catalogue (staff only)
    CALLS_READ = "calls:read"  # calls, contacts, the calls topic
    CALLS_CREATE = "calls:create"  # place a call
    CALLS_ANSWER = "calls:answer"  # accept, decline, hang up
    CALLS_GUEST = "calls:guest"  # a guest link's own call (guests only)
    GUESTS_ADMIN = "guests:admin"  # guest links (staff only)
    DIAGNOSTICS_READ = "diagnostics:read"
    SIM_TRUTH = "sim:truth"  # the simulator's ground truth
    APPS_ADMIN = "apps:admin"  # register, list and revoke apps (staff only)
    APPS_WEBHOOKS = "apps:webhooks"  # an app's own webhooks (each event still needs its own scope)
    TABLET_PAGE = "tablet:page"  # an app's own page in the kiosk's Activities


# Motion scopes: an app holding one must also hold the control lease when it uses it (staff > emergency flow >
# guest calls > apps); no scope overrides the e-stop or a safety stop (the motion gate decides after this).
MOTION = frozenset({Scope.TASKS_WRITE, Scope.DRIVE_TELEOP, Scope.AXIS_MOVE, Scope.SERVICES_REQUEST})

# The core's task types and the scope POST /tasks needs for each (components give theirs to register_task_type)
TASK_SCOPES = {"navigate": Scope.TASKS_WRITE, "approach": Scope.PERSONS_READ}

# Never granted to an app: releasing the e-stop, administration, what only a device or a guest link does.
STAFF_ONLY = frozenset({
    Scope.ESTOP_RELEASE, Scope.ALERTS_ADMIN, Scope.TABLETS_ADMIN, Scope.GUESTS_ADMIN, Scope.APPS_ADMIN,
    Scope.MAP_WRITE, Scope.LOCALIZATION_WRITE, Scope.SIM_TRUTH, Scope.TABLET_KIOSK, Scope.CALLS_GUEST,
    Scope.PERSONS_REPORT, Scope.CALLS_CREATE, Scope.CALLS_ANSWER,
})
APP_SCOPES = frozenset(Scope) - STAFF_ONLY

_VIEW = frozenset({
    Scope.ROBOT_READ, Scope.MAP_READ, Scope.PERSONS_READ, Scope.PLAN_READ, Scope.REMINDERS_READ,
    Scope.EMERGENCIES_READ, Scope.SERVICES_READ,
})
_TABLET = _VIEW | {
    Scope.TASKS_WRITE, Scope.DRIVE_TELEOP, Scope.AXIS_MOVE, Scope.LOCALIZATION_WRITE, Scope.ESTOP_TRIGGER,
    Scope.ESTOP_RELEASE, Scope.RESIDENTS_READ, Scope.REMINDERS_ANSWER, Scope.ALERTS_READ, Scope.EMERGENCIES_REPORT,
    Scope.EMERGENCIES_ANSWER, Scope.SERVICES_REQUEST, Scope.TABLET_DISPLAY, Scope.TABLET_HOME, Scope.TABLET_KIOSK,
    Scope.CALLS_READ, Scope.CALLS_CREATE, Scope.CALLS_ANSWER,
}

# The roles as named scope sets: each role may do exactly what it could before scopes existed.
ROLE_SCOPES: dict[Role, frozenset[Scope]] = {
    Role.OPERATOR: frozenset(Scope) - {Scope.TABLET_KIOSK, Scope.CALLS_GUEST, Scope.RESIDENTS_DIRECTORY},
    Role.TABLET: frozenset(_TABLET),
    Role.APP: _VIEW | {Scope.RESIDENTS_DIRECTORY},
    Role.DETECTOR: frozenset({Scope.PERSONS_REPORT, Scope.EMERGENCIES_REPORT}),
    Role.SENSOR: frozenset({Scope.EMERGENCIES_REPORT}),
    Role.GUEST: frozenset({Scope.CALLS_CREATE, Scope.CALLS_ANSWER, Scope.CALLS_GUEST}),
}


@dataclass(frozen=True)
class Principal:
    """Who asks: the role (an app token's is ``app``), its scopes, and the app's id and name for an app token."""

    role: Role
    scopes: frozenset[Scope]
    app: str | None = None
    name: str | None = None

    def who(self) -> str:
        """How a refusal names the caller: "role 'tablet'", "app 'Mood check-in'"."""
        return f"role '{self.role.value}'" if self.app is None else f"app '{self.name}'"


def role_principal(role: Role) -> Principal:
    return Principal(role, ROLE_SCOPES[role])


def parse_scopes(names: list[str], field: str = "scopes") -> frozenset[Scope]:
    """The scopes an app may be granted, by name; ValueError naming the first unknown or staff-only one."""
    out: set[Scope] = set()
    for name in names:
        try:
            scope = Scope(name)
        except ValueError:
            raise ValueError(f"{field}: unknown scope {name!r} (known: {', '.join(sorted(APP_SCOPES))})") from None
        if scope in STAFF_ONLY:
            raise ValueError(f"{field}: {name!r} is not granted to apps (staff only)")
        out.add(scope)
    return frozenset(out)
