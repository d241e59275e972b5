"""Configuration: TOML files validated by pydantic models with units and bounds (unknown keys are errors)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError, model_validator

from .config_base import Metres, NonNegative, Section
from .errors import ConfigError
from .localization.config import LocalizationConfig
from .mapping.costmap import CostmapConfig
from .slam.config import MappingConfig
from .navigation.config import NavigationConfig
from .perception.persons import PersonsConfig
from .hardware.axis.config import GrblConfig
from .hardware.base.config import ArduinoConfig
from .planning.approach import ApproachConfig
from .tasks.approach import ApproachTaskConfig
from .sim.detector import SimDetectorConfig
from .sim.dock import ChargerSim
from .planning.controller import ControllerConfig
from .planning.global_planner import PlannerConfig
from .messages import MountPose
from .care.alerts.config import AlertsConfig
from .care.emergencies.config import EmergenciesConfig
from .care.residents.config import ResidentsConfig
from .care.reminders.config import RemindersConfig
from .care.services.config import ServicesConfig
from .care.tablet.config import TabletConfig
from .apps.config import AppsConfig
from .integrations.mqtt.config import MqttConfig
from .calls.config import CallsConfig
from .autonomy.config import AutonomyConfig

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CONFIG = PACKAGE_ROOT / "config" / "sim.toml"



HOST_ENTRY = r"^(@self|\*|(\*\.)?[a-z0-9]([a-z0-9.\-]*[a-z0-9])?|[0-9a-f:.]+)$"


class ConnectionShares(Section):
    """The most of ``[server] max_connections`` each role below operator may hold (connections that sent its token);
    what they leave together is the operators' reserve."""

    tablet: float = Field(0.25, gt=0, le=0.9, description="[fraction of max_connections] the tablets' connections")
    detector: float = Field(0.125, gt=0, le=0.9, description="[fraction of max_connections] the person detectors'")
    app: float = Field(0.125, gt=0, le=0.9, description="[fraction of max_connections] third-party apps'")
    sensor: float = Field(0.125, gt=0, le=0.9, description="[fraction of max_connections] stationary sensors'")
    operator_reserve: float = Field(
        0.125, ge=0.05, le=0.9,
        description="[fraction of max_connections] never held by the roles above together (they may share the rest)",
    )

    @model_validator(mode="after")
    def _reserve_left(self) -> ConnectionShares:
        total = self.tablet + self.detector + self.app + self.sensor
        if total + self.operator_reserve > 1.0 + 1e-9:
            raise ValueError(
                f"tablet + detector + app + sensor = {total:g} leaves less than operator_reserve "
                f"({self.operator_reserve:g}) of max_connections"
            )
        return self

    def roles(self) -> dict[str, float]:
        return {"tablet": self.tablet, "detector": self.detector, "app": self.app, "sensor": self.sensor}


class ServerConfig(Section):
    host: str = "127.0.0.1"
    allowed_hosts: list[Annotated[str, Field(pattern=HOST_ENTRY, max_length=253)]] = Field(
        default_factory=lambda: ["@self"], min_length=1, max_length=64,
        description="Host header values answered (else 400): names, addresses, '*.domain' for a domain's names, "
        "'@self' for this machine's (localhost, its host name and name.local, each interface's address), '*' any",
    )
    port: int = Field(8080, ge=0, le=65535)
    data_dir: str = Field("var", description="directory for the store and tokens, relative to the config file")
    time_scale: float = Field(1.0, gt=0, le=100, description="simulated seconds per wall-clock second")
    control_rate: float = Field(20.0, ge=5, le=200, description="[Hz] safety/drive control loop")
    loop_watchdog: float = Field(
        0.25, ge=0.05, le=2.0,
        description="[s] the watchdog process stops the drive when the control loop stalls this long (a simulated "
        "drive drops a command this old)",
    )
    ws_compression: bool = Field(
        False, description="offer permessage-deflate to WebSocket clients: a scan in about 40 % of its 6.5 kB, "
        "but every message compressed once per client on the event loop (a fifth of the loop's time with 20 clients)"
    )
    max_connections: int = Field(256, ge=8, le=10000, description="open HTTP/WebSocket connections, all clients")
    max_connections_per_client: int = Field(32, ge=2, le=1000, description="open connections from one address")
    connection_shares: ConnectionShares = ConnectionShares()
    slow_lane_per_turn: int = Field(
        2, ge=1, le=100000, description="requests below operator (and not the e-stop) that enter the app per turn "
        "of the event loop; the rest wait their turn, so a burst of them cannot hold up an e-stop"
    )
    read_lane_per_turn: int = Field(
        4, ge=1, le=100000, description="[connections] kept-alive connections below operator whose new request is "
        "read and parsed per turn of the event loop; the rest wait, paused (never an e-stop's request line)"
    )
    accept_batch: int = Field(
        16, ge=1, le=4096, description="most connections accepted in one event-loop step (a flood of new "
        "connections then delays the control loop by at most this many connection set-ups)"
    )
    listen_queue: int = Field(
        2048, ge=16, le=65535, description="the kernel's queue of connections not yet accepted (bounded by "
        "net.core.somaxconn)"
    )
    header_timeout: float = Field(10.0, gt=0, le=120, description="[s] to send a request's line and headers")
    body_timeout: float = Field(10.0, gt=0, le=600, description="[s] to send a request's body after its headers")
    keep_alive_timeout: float = Field(5.0, gt=0, le=120, description="[s] an idle keep-alive connection is closed")
    max_body_bytes: int = Field(
        65536, ge=1024, le=1024 * 1024, description="[bytes] larger request bodies with a token get 413 (checked "
        "while reading; JSON bodies at most 64 KiB whatever this says)"
    )
    public_max_body_bytes: int = Field(
        4096, ge=256, le=65536, description="[bytes] larger bodies of requests without a token (pairing, pages) get "
        "413 (checked while reading)"
    )
    public_body_timeout: float = Field(
        2.0, gt=0, le=60, description="[s] to send the body of a request without a token (else 408, closed)"
    )

    @model_validator(mode="after")
    def _watchdog_beyond_periods(self) -> ServerConfig:
        if self.loop_watchdog <= 1.0 / self.control_rate:
            raise ValueError(
                f"loop_watchdog = {self.loop_watchdog:g} s must exceed the control period (1 / control_rate = "
                f"{1.0 / self.control_rate:g} s), else every period counts as a stall and the drive is stopped"
            )
        return self


class AuthConfig(Section):
    token_file: str = Field("tokens.json", description="hashed tokens, relative to data_dir")
    generate: bool = Field(False, description="create random tokens on first run (simulation)")
    ws_ticket_ttl: float = Field(30.0, gt=0, le=600, description="[s] lifetime of a one-shot WebSocket ticket")
    user_file: str = Field("users.json", description="staff accounts (scrypt hashes, roles), relative to data_dir")
    session_ttl: float = Field(
        43200.0, ge=60, le=604800, description="[s] a staff login ends after this long without a request (12 h)"
    )


class MountConfig(Section):
    x: Metres = 0.0
    y: Metres = 0.0
    z: NonNegative = 0.0
    roll_deg: float = Field(0.0, ge=-180, le=180)
    pitch_deg: float = Field(0.0, ge=-90, le=90, description="[deg] > 0 looks down")
    yaw_deg: float = Field(0.0, ge=-180, le=180)

    def pose(self) -> MountPose:
        return MountPose(
            self.x, self.y, self.z, math.radians(self.roll_deg), math.radians(self.pitch_deg), math.radians(self.yaw_deg)
        )


class RobotConfig(Section):
    radius: float = Field(0.25, gt=0.05, le=1.0, description="[m] circular footprint")
    height: float = Field(1.25, gt=0.2, le=2.5, description="[m] overall height incl. tablet at the top")
    max_linear: float = Field(0.5, gt=0, le=1.5, description="[m/s]")
    max_angular: float = Field(1.5, gt=0, le=6.0, description="[rad/s]")
    max_linear_accel: float = Field(0.6, gt=0, le=5.0, description="[m/s^2]")
    max_angular_accel: float = Field(2.5, gt=0, le=20.0, description="[rad/s^2]")
    teleop_deadman: float = Field(0.5, gt=0.05, le=2.0, description="[s] teleop command lifetime")
    wheel_base: float = Field(0.32, gt=0.05, le=1.5, description="[m] distance between the drive wheels")
    wheel_radius: float = Field(0.0625, gt=0.005, le=0.5, description="[m]")


class DriveConfig(Section):
    backend: Literal["sim", "ros_arduino_bridge", "none"] = "sim"
    port: str | None = None
    baudrate: int = Field(57600, gt=0)


class LidarConfig(Section):
    backend: Literal["sim", "rplidar", "ld06", "none"] = Field(
        "sim", description="'none': no lidar; the motion gate then does not wait for scans (teleop on a bench)"
    )
    port: str | None = None
    rate: float = Field(10.0, ge=1, le=40, description="[Hz] revolutions per second")
    beams: int = Field(360, ge=16, le=4096)
    range_min: float = Field(0.15, ge=0, le=1.0, description="[m]")
    range_max: float = Field(12.0, gt=1, le=40, description="[m]")
    baudrate: int | None = Field(
        None, ge=9600, le=4000000,
        description="[bit/s] serial line speed; default the device's (RPLIDAR A1/A2M8 115200, A2M12/A3 256000, LD06 230400)",
    )
    scan_mode: Literal["standard", "force"] = Field(
        "standard", description="RPLIDAR: legacy SCAN, or FORCE_SCAN (streams before the motor speed is stable)"
    )
    mount: MountConfig = MountConfig(x=0.0, z=0.20)
    stale_after: float = Field(
        0.5, gt=0, le=5,
        description="[s] drive stops when no scan arrived for this long, or for two of the lidar's own turns if longer",
    )

    @model_validator(mode="after")
    def _ranges(self) -> LidarConfig:
        if self.range_min >= self.range_max:
            raise ValueError("range_min must be below range_max")
        return self


class CameraConfig(Section):
    backend: Literal["sim", "realsense", "none"] = "sim"
    rate: float = Field(5.0, ge=0.5, le=60, description="[Hz]")
    width: int = Field(80, ge=8, le=1280, description="[px]")
    height: int = Field(60, ge=6, le=800, description="[px]")
    hfov_deg: float = Field(87.0, gt=10, lt=170)
    vfov_deg: float = Field(58.0, gt=10, lt=170)
    range_max: float = Field(4.0, gt=0.3, le=10, description="[m]")
    mount: MountConfig = MountConfig(x=0.12, z=0.95, pitch_deg=45.0)


class AxisPresets(Section):
    lying: NonNegative = 0.10
    sitting: NonNegative = 0.45
    standing: NonNegative = 0.80


class AxisConfig(Section):
    backend: Literal["sim", "grbl", "none"] = "sim"
    port: str | None = None
    min_height: NonNegative = Field(0.0, description="[m] carriage height at the lower limit switch")
    max_height: float = Field(0.85, gt=0, le=2.0, description="[m] travel to the upper limit switch")
    speed: float = Field(0.08, gt=0, le=1.0, description="[m/s]")
    tablet_offset: NonNegative = Field(0.35, description="[m] tablet centre above the floor at carriage height 0")
    presets: AxisPresets = AxisPresets()
    home_on_start: bool = True

    @model_validator(mode="after")
    def _presets_in_range(self) -> AxisConfig:
        if self.min_height >= self.max_height:
            raise ValueError("min_height must be below max_height")
        for name in ("lying", "sitting", "standing"):
            h = getattr(self.presets, name)
            if not self.min_height <= h <= self.max_height:
                raise ValueError(f"presets.{name} = {h} m lies outside [{self.min_height}, {self.max_height}] m")
        return self


class BatteryConfig(Section):
    backend: Literal["sim", "ros_arduino_bridge", "none"] = "sim"
    capacity_wh: float = Field(360.0, gt=1, le=5000, description="[Wh]")
    v_empty: float = Field(21.0, gt=0, le=60, description="[V]")
    v_full: float = Field(29.4, gt=0, le=60, description="[V]")
    low_percentage: float = Field(0.2, ge=0, le=1, description="warn below this state of charge")
    critical_percentage: float = Field(
        0.05, ge=0, le=1, description="below this state of charge (0..1) motion tasks other than going to charge are refused"
    )
    charge_location: str = Field(
        "charger", min_length=1, max_length=64, description="the named location a navigate task may still go to"
    )
    resume_percentage: float = Field(
        0.8, ge=0, le=1, description="scheduled work resumes once charging brought the state of charge (0..1) here"
    )

    @model_validator(mode="after")
    def _voltages(self) -> BatteryConfig:
        if self.v_empty >= self.v_full:
            raise ValueError("v_empty must be below v_full")
        if self.critical_percentage > self.low_percentage:
            raise ValueError("critical_percentage must not exceed low_percentage")
        if self.resume_percentage <= self.low_percentage:
            raise ValueError("resume_percentage must be above low_percentage")
        return self


class BumperConfig(Section):
    backend: Literal["sim", "ros_arduino_bridge", "none"] = "sim"


DEVICE_SECTIONS = ("drive", "lidar", "camera", "axis", "battery", "bumper")


class SimStart(Section):
    x: Metres = 0.0
    y: Metres = 0.0
    theta_deg: float = Field(0.0, ge=-360, le=360)


class SimConfig(Section):
    world: str = Field("worlds/care_home.toml", description="world file, relative to the config file")
    seed: int = Field(1, ge=0)
    start: SimStart | None = None
    physics_rate: float = Field(50.0, ge=10, le=1000, description="[Hz] kinematics integration rate")
    wheel_radius_error_left: float = Field(0.01, ge=-0.2, le=0.2, description="relative odometry bias")
    wheel_radius_error_right: float = Field(0.0, ge=-0.2, le=0.2, description="relative odometry bias")
    wheel_noise: NonNegative = Field(0.01, le=0.5, description="relative per-step wheel speed noise")
    lidar_range_noise: NonNegative = Field(0.01, le=0.2, description="relative range noise (1 sigma)")
    lidar_dropout: float = Field(0.01, ge=0, le=0.9, description="share of beams without a return")
    depth_noise: NonNegative = Field(0.005, le=0.2, description="[m] depth noise at 1 m (grows with z^2)")
    battery_start: float = Field(0.9, ge=0, le=1, description="initial state of charge")
    idle_power_w: float = Field(12.0, ge=0, le=500, description="[W]")
    motion_power_w: float = Field(40.0, ge=0, le=2000, description="[W] extra at full speed")
    detector: SimDetectorConfig = SimDetectorConfig()
    charger: ChargerSim = ChargerSim()
    emulate_devices: bool = Field(
        False, description="serial backends talk to byte-exact emulators of their devices, fed by this simulator"
    )


class MapConfig(Section):
    file: str = Field("worlds/care_home.yaml", description="map_server YAML, relative to the config file")
    name: str | None = Field(
        None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
        description="the configured map's name in GET /status (map.name) as fleet managers see it; default: the map "
        "file's name without .yaml (an activated built map is always named by its file)",
    )
    level: str = Field(
        "L1", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
        description="the building level (floor) the robot's maps cover, as Open-RMF's building map names it (status "
        "map.level)",
    )


class StoreConfig(Section):
    path: str = Field("mobika.sqlite3", description="SQLite file, relative to data_dir")
    pose_save_interval: float = Field(2.0, gt=0.1, le=600, description="[s]")


class SafetyConfig(Section):
    start_latched: Literal["unclean", "always", "never"] = Field(
        "unclean",
        description="when the robot comes up with the e-stop latched although it was released: after an unclean stop "
        "(killed, crashed, power lost), at every start, or never; a latch that was on when the daemon stopped is "
        "always restored",
    )


class WebSocketQuotas(Section):
    """Concurrent WebSocket clients per role: a role can never take another role's slots."""

    operator: int = Field(12, ge=1, le=500)
    tablet: int = Field(8, ge=1, le=500)
    detector: int = Field(4, ge=1, le=500)
    app: int = Field(8, ge=0, le=500)
    sensor: int = Field(0, ge=0, le=500, description="stationary sensors only report emergencies: no WebSocket")
    guest: int = Field(8, ge=0, le=500, description="guests of telepresence calls (signalling only)")


class WebSocketConfig(Section):
    max_rate: float = Field(30.0, gt=0, le=100, description="[Hz] highest rate a client may ask for")
    ping_interval: float = Field(
        3.0, ge=0.5, le=30, description="[s] the server pings a client that heartbeats ({\"op\": \"ping\"}) this often"
    )
    stale_after: float = Field(
        9.0, ge=2, le=60, description="[s] a client that heartbeats and sends nothing this long is closed (4408)"
    )
    quotas: WebSocketQuotas = WebSocketQuotas()

    @model_validator(mode="after")
    def _heartbeat(self) -> WebSocketConfig:
        if self.stale_after <= self.ping_interval:
            raise ValueError(f"stale_after ({self.stale_after} s) must exceed ping_interval ({self.ping_interval} s)")
        return self


class Config(Section):
    server: ServerConfig = ServerConfig()
    auth: AuthConfig = AuthConfig()
    robot: RobotConfig = RobotConfig()
    drive: DriveConfig = DriveConfig()
    lidar: LidarConfig = LidarConfig()
    camera: CameraConfig = CameraConfig()
    axis: AxisConfig = AxisConfig()
    battery: BatteryConfig = BatteryConfig()
    bumper: BumperConfig = BumperConfig()
    sim: SimConfig | None = None
    map: MapConfig = MapConfig()
    localization: LocalizationConfig = LocalizationConfig()
    costmap: CostmapConfig = CostmapConfig()
    planner: PlannerConfig = PlannerConfig()
    controller: ControllerConfig = ControllerConfig()
    navigation: NavigationConfig = NavigationConfig()
    persons: PersonsConfig = PersonsConfig()
    approach: ApproachConfig = ApproachConfig()
    approach_task: ApproachTaskConfig = ApproachTaskConfig()
    arduino: ArduinoConfig = ArduinoConfig()
    grbl: GrblConfig = GrblConfig()
    store: StoreConfig = StoreConfig()
    safety: SafetyConfig = SafetyConfig()
    websocket: WebSocketConfig = WebSocketConfig()
    alerts: AlertsConfig = AlertsConfig()
    residents: ResidentsConfig = ResidentsConfig()
    reminders: RemindersConfig = RemindersConfig()
    emergencies: EmergenciesConfig = EmergenciesConfig()
    services: ServicesConfig = ServicesConfig()
    tablet: TabletConfig = TabletConfig()
    calls: CallsConfig = CallsConfig()
    autonomy: AutonomyConfig = AutonomyConfig()
    apps: AppsConfig = AppsConfig()
    mapping: MappingConfig | None = MappingConfig()
    mqtt: MqttConfig | None = None

    base_dir: Path = Field(Path("."), exclude=True, description="directory of the config file (set by the loader)")
    source: str = Field("<defaults>", exclude=True)

    @property
    def simulated(self) -> bool:
        return self.sim is not None

    def resolve(self, rel: str) -> Path:
        """A path from the config, relative to the config file's directory."""
        p = Path(rel).expanduser()
        return p if p.is_absolute() else (self.base_dir / p).resolve()

    def data_dir(self) -> Path:
        return self.resolve(self.server.data_dir)

    def hardware_devices(self) -> list[str]:
        """The devices that talk to real hardware (not 'sim', not 'none', not emulated by ``[sim]``)."""
        emulated = self.sim is not None and self.sim.emulate_devices
        return [
            name for name in DEVICE_SECTIONS
            if getattr(self, name).backend not in ("sim", "none") and not (emulated and name != "camera")
        ]

    @model_validator(mode="after")
    def _backends_consistent(self) -> Config:
        seeing = [name for name in ("lidar", "camera") if getattr(self, name).backend == "sim"]
        if seeing and self.sim is None:
            raise ValueError(
                f"backend 'sim' of [{', '.join(seeing)}] needs a simulated world to see ([sim]); "
                "use backend = 'none' for no device"
            )
        return self


def _format_error(source: str, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown option"
        lines.append(f"{source}: {key}: {msg}")
    return "\n".join(lines)


def parse_config(text: str, source: str = "<string>", base_dir: Path | None = None) -> Config:
    """Validate TOML text; raise ConfigError naming source, key and reason."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from err
    for forbidden in ("base_dir", "source"):
        if forbidden in raw:
            raise ConfigError(f"{source}: {forbidden}: unknown option")
    try:
        cfg = Config.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(_format_error(source, err)) from err
    return cfg.model_copy(update={"base_dir": (base_dir or Path(".")).resolve(), "source": source})


def load_config(path: str | Path | None = None) -> Config:
    """Load and validate a config file (the simulation config by default)."""
    p = Path(path) if path is not None else DEFAULT_CONFIG
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{p}: cannot read config: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise ConfigError(f"{p}: not UTF-8 text: {err}") from err
    return parse_config(text, str(p), p.resolve().parent)
