"""Shared fixtures: simulation configs in a temporary directory, known tokens, a free port."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from mobika_server.config import PACKAGE_ROOT, Config, load_config

pytest.register_assert_rewrite("browserharness")  # its asserts fail with the values, as in the test modules

WORLDS = PACKAGE_ROOT / "config" / "worlds"
# real data kept in the repository (sources and licences in tests/data/*/SOURCES.md); no test reads outside the checkout
TEST_DATA = Path(__file__).resolve().parent / "data"
TURTLEBOT3 = TEST_DATA / "maps" / "turtlebot3_world.yaml"
INTEL_LOG = TEST_DATA / "datasets" / "intel-corrected.log.gz"
TOKENS = {
    "operator": "operator-token-0123456789",
    "tablet": "tablet-token-0123456789",
    "detector": "detector-token-0123456789",
    "app": "app-token-0123456789",
    "sensor": "sensor-token-0123456789",
}
TOKEN_ENV = {f"MOBIKA_TOKEN_{role.upper()}": token for role, token in TOKENS.items()}


# The building's cameras as an external detector has them: the lounge seen from its door, the corridor from its east
# end (with the robot's camera, every bundled person is tracked from the start; camera model, walls occlude)
BUILDING_CAMERAS = """
[[sim.detector.room_cameras]]
name = "lounge"
x = 4.7
y = 4.35
yaw_deg = -110.0
hfov_deg = 120.0
range_max = 8.0
[[sim.detector.room_cameras]]
name = "corridor"
x = 14.8
y = 5.3
yaw_deg = 180.0
range_max = 10.0
"""


# The evaluations' day rates (day_config in mobika_server/evaluation/care.py): lidar 2 Hz, depth 1 Hz, control 10 Hz,
# physics 20 Hz, at a fraction of the CPU of the shipped rates (the detector keeps its 5 Hz: with day_config's 2 Hz the
# reminder tests took 154 CPU-s, without it 92). Scenarios whose point does not depend on the sensor rates (care
# services, presence) run at these; rate-sensitive tests (watchdog, wire protocols, control-loop lag, teleop, bumper,
# localization) keep the shipped ones.
DAY_SERVER, DAY_SIM = "control_rate = 10.0", "physics_rate = 20.0"
SENSOR_SECTIONS = {"lidar": "rate = 2.0", "camera": "rate = 1.0"}
# an approach's goal rated afresh 5 times a second, not at every control step: a care scenario's approach is to a
# resident sitting still (the plan was 37 % of a reminder test's CPU at 10 Hz; at 2 Hz the declined test's dose was
# never shown, not traced); the approach tests keep their rates
DAY_SECTIONS = {**SENSOR_SECTIONS, "approach_task": "rate = 5.0"}
RATES = ("full", "day")
# the lidar's and the camera's day rates as sections of their own, for an EvalRobot's overrides (it writes [server]
# and [sim] itself): the sensors are most of a lockstep run's CPU
DAY_SENSORS = "".join(f"[{section}]\n{line}\n" for section, line in SENSOR_SECTIONS.items())


def _with_day_rates(extra: str) -> str:
    """``extra`` with the day rates of DAY_SECTIONS, each in its section if ``extra`` has it."""
    for section, line in DAY_SECTIONS.items():
        header = f"[{section}]\n"
        extra = extra.replace(header, f"{header}{line}\n", 1) if header in extra else f"{extra}\n{header}{line}\n"
    return extra


def write_sim_config(
    directory: Path, extra: str = "", sim_extra: str = "", server_extra: str = "", rates: str = "full"
) -> Path:
    """A simulation config using the bundled world, with its data in ``directory``.

    No kiosk runs unless a test says so: without a [tablet] section in ``extra``, reminders count as shown on
    arrival and no 'tablet offline' alert is raised ([tablet] require_kiosk = false). ``rates``: "full" (the
    shipped sensor, control and physics rates) or "day" (the day rates above).
    """
    if rates not in RATES:
        raise ValueError(f"rates must be one of {RATES}, not {rates!r}")
    path = directory / "sim.toml"
    if "[tablet]" not in extra:
        extra += "\n[tablet]\nrequire_kiosk = false\n"
    if rates == "day":
        server_extra, sim_extra = f"{DAY_SERVER}\n{server_extra}", f"{DAY_SIM}\n{sim_extra}"
        extra = _with_day_rates(extra)
    path.write_text(
        f"""
[server]
data_dir = "{directory / 'data'}"
{server_extra}

[auth]
generate = false

[sim]
world = "{WORLDS / 'care_home.toml'}"
seed = 7
{sim_extra}

[map]
file = "{WORLDS / 'care_home.yaml'}"
{extra}
""",
        encoding="utf-8",
    )
    return path


@pytest.fixture(params=["compiled", "numpy"])
def grid_search(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Runs a test on the compiled grid searches (``_gridsearch.c``) and again on the numpy/scipy fallback."""
    from mobika_server.planning import compiled

    if request.param == "compiled" and compiled.gridsearch is None:
        pytest.skip("the _gridsearch extension is not built (tests/test_gridsearch.py fails in CI then)")
    if request.param == "numpy":
        monkeypatch.setattr(compiled, "gridsearch", None)
    return request.param


@pytest.fixture
def sim_config_path(tmp_path: Path) -> Path:
    return write_sim_config(tmp_path)


@pytest.fixture
def sim_config(sim_config_path: Path) -> Config:
    return load_config(sim_config_path)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKENS[role]}"}


# The files that take longest (a full run's setup + call + teardown seconds per file, longest first). xdist's loadfile
# hands out whole files in collection order (pyproject's --no-loadscope-reorder: not by test count), so these start
# first and the short files fill in at the end: the workers finish together instead of one running a long file
# alone.
LONGEST_FILES = ("test_calls_browser.py", "test_navigation_scenarios.py", "test_calls_browser_guests.py",
    "test_approach_eval.py", "test_kiosk.py", "test_reminders.py", "test_dashboard.py", "test_dashboard_tasks.py",
    "test_ward.py", "test_kill9_safety.py", "test_kiosk_emergency.py", "test_navigation_localization.py",
    "test_rmf_adapter.py", "test_emergency_eval.py", "test_kiosk_offline.py", "test_tablet_presence.py",
    "test_kiosk_apps.py", "test_emergency_home.py", "test_services_eval.py", "test_dashboard_forms.py",
    "test_evidence_chain.py", "test_mqtt.py", "test_care_eval.py", "test_guests_dashboard.py",
    "test_reminders_given.py", "test_reminders_dashboard.py", "test_daemon.py", "test_emergencies.py",
    "test_ward_given.py", "test_person_waits.py", "test_approach_task.py", "test_eval_home.py",
    "test_dashboard_axe.py", "test_calls_signalling.py", "test_scope_matrix.py", "test_ward_guests.py",
    "test_dashboard_mapping.py", "test_recording_kill.py", "test_navigation_world.py",
    "test_emergencies_dashboard.py", "test_emergency_rounds.py", "test_hil.py", "test_dashboard_services.py",
    "test_reminder_on_dock.py", "test_alerts.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
