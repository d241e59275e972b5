"""The simulated robot in its world: drive, odometry, collisions, lidar, depth camera, axis, bumper, battery."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import Config, SimConfig
from ..geometry import wrap_angle
from ..messages import AxisState, BatteryState, BumperState, DepthFrame, LaserScan, Odometry, Pose2D, Twist
from .axis import SimAxis
from .battery import SimBattery
from .collision import CollisionModel
from .contact import Contact, touched
from .depth import SimDepthCamera
from .kinematics import DiffDrive, WheelOdometry
from .lidar import SimLidar
from .still import RenderJob
from .world import World, load_world

BUMPER_LATCH = 0.2  # [s] the bumper reads pressed this long after the last refused step
CONTACT_RELEASE = 0.02  # [m] a contact event ends once the clearance exceeds radius + this


class Simulator:
    """Time-explicit, seeded simulation: ``step(dt)`` advances physics in substeps of at most 1 / physics_rate.

    Every sensor has its own random stream spawned from cfg.sim.seed, so equal seeds and equal call sequences
    give identical outputs, and reading one sensor never changes another's noise.
    """

    def __init__(self, cfg: Config, world: World) -> None:
        sim = cfg.sim or SimConfig()
        self.cfg, self.world = cfg, world
        self._h = 1.0 / sim.physics_rate  # [s]
        odo_rng, lidar_rng, depth_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(sim.seed).spawn(3))
        start = world.start
        if sim.start is not None:
            start = Pose2D(sim.start.x, sim.start.y, wrap_angle(math.radians(sim.start.theta_deg)))
        r = cfg.robot
        self._drive = DiffDrive(r, start.as_tuple())
        self._odom = WheelOdometry(
            r, sim.wheel_radius_error_left, sim.wheel_radius_error_right, sim.wheel_noise, odo_rng
        )
        self._collision = CollisionModel(world, r.height)
        self._lidar = SimLidar(world, cfg.lidar, sim.lidar_range_noise, sim.lidar_dropout, lidar_rng)
        self._camera = SimDepthCamera(world, cfg.camera, sim.depth_noise, depth_rng)
        self._axis = SimAxis(cfg.axis)
        self._battery = SimBattery(cfg.battery, sim.battery_start, sim.idle_power_w, sim.motion_power_w, sim.charger)
        self._charger = sim.charger
        self._docked_at: tuple[Any, ...] = ()  # (pose, docks, answer) of the last docked()
        self._time = 0.0
        self._commanded_at = 0.0
        self._contact = False
        self._bumped_at = -math.inf
        self.collisions = 0
        self.contacts: list[Contact] = []  # each contact event: what the candidate pose touched (sim/contact.py)

    @classmethod
    def from_config(cls, cfg: Config) -> Simulator:
        """Load the world file cfg.sim.world (relative to the config file) and build the simulator."""
        sim = cfg.sim or SimConfig()
        return cls(cfg, load_world(cfg.resolve(sim.world)))

    @property
    def time(self) -> float:
        """Simulated time [s] since start."""
        return self._time

    def step(self, dt: float) -> None:
        """Advance the simulation by dt [s] (split into equal substeps no longer than 1 / physics_rate)."""
        if not dt > 0.0:
            return
        n = max(1, math.ceil(dt / self._h - 1e-9))
        for _ in range(n):
            self._substep(dt / n)

    def _substep(self, h: float) -> None:
        radius = self.cfg.robot.radius
        near = radius + CONTACT_RELEASE
        d = self._drive
        self._time += h
        if d.at_rest:  # standing: no step to propose, nothing to collide with (most steps of an idle robot)
            d.rest()
            self._settle(h, near)
            return
        v, w, cand = d.propose(h)
        x, y, _ = d.pose
        if (cand[0], cand[1]) != (x, y):
            c_new = self._collision.clearance(cand[0], cand[1], near)
            if c_new < radius and c_new <= self._collision.clearance(x, y, near):
                d.halt()
                self._bumped_at = self._time
                if not self._contact:
                    self._contact = True
                    self.collisions += 1
                    world, height = self._collision.world, self.cfg.robot.height
                    self.contacts.append(touched(world, Pose2D(*cand), height, self._time))
            else:
                d.accept(v, w, cand)
        else:
            d.accept(v, w, cand)
        self._settle(h, near)

    def _settle(self, h: float, near: float) -> None:
        """After the base's step of h [s]: the contact event, the odometry, the battery and the tablet axis."""
        d = self._drive
        if self._contact and self._time > self._bumped_at:
            self._contact = self._collision.clearance(*d.pose[:2], near) <= near
        self._odom.update(d.moved_v, d.moved_w, h)
        self._battery.step(h, d.moved_v / self.cfg.robot.max_linear, self.docked() is not None)
        self._axis.step(h)

    def resting(self) -> bool:
        """A step would change nothing but the time, the battery's charge and the odometry's noise draws: the base at
        rest with a zero command, no contact and the bumper released, the tablet axis still."""
        return (self._drive.at_rest and not self._contact and not self._axis.moving
                and self._time - self._bumped_at > BUMPER_LATCH + 1e-9)

    def set_velocity_command(self, linear: float, angular: float) -> None:
        """Command the base: linear [m/s], angular [rad/s]; clamped to the robot limits, held until changed."""
        self._drive.command(linear, angular)
        self._commanded_at = self._time

    @property
    def commanded_at(self) -> float:
        """Simulated time [s] of the newest velocity command."""
        return self._commanded_at

    def commanded(self) -> tuple[float, float]:
        """The velocity command the base holds now: linear [m/s], angular [rad/s]."""
        return self._drive.cmd_v, self._drive.cmd_w

    def odometry(self) -> Odometry:
        o = self._odom
        return Odometry(self._time, Pose2D(*o.pose), Twist(o.v, o.w))

    def truth(self) -> Pose2D:
        """True pose of base_link in the map frame."""
        return Pose2D(*self._drive.pose)

    def truth_twist(self) -> Twist:
        """True velocity of the base [m/s, rad/s]."""
        return Twist(self._drive.v, self._drive.w)

    def set_truth(self, pose: Pose2D) -> None:
        """Teleport the robot (kidnap); it stands still afterwards, odometry is not told."""
        self._drive.pose = (pose.x, pose.y, wrap_angle(pose.theta))
        self._drive.halt()
        self._contact = False

    def scan(self) -> LaserScan:
        return self._lidar.scan(self.truth(), self._time)

    def scan_job(self) -> RenderJob[LaserScan]:
        """The scan of now as a call that may run in another thread (see :meth:`SimLidar.scan_job`)."""
        return self._lidar.scan_job(self.truth(), self._time)

    def depth_frame(self) -> DepthFrame:
        return self._camera.render(self.truth(), self._time)

    def depth_job(self) -> RenderJob[DepthFrame]:
        """The depth frame of now as a call that may run in another thread (see :meth:`SimDepthCamera.render_job`)."""
        return self._camera.render_job(self.truth(), self._time)

    def bumper(self) -> BumperState:
        return BumperState(self._time, self._time - self._bumped_at <= BUMPER_LATCH + 1e-9)

    def battery(self) -> BatteryState:
        return self._battery.state(self._time)

    def docked(self) -> str | None:
        """The dock whose contacts the robot touches now (within the charger's pose tolerance), or None."""
        pose, docks, last = self._drive.pose, self.world.docks, self._docked_at
        if last and last[0] == pose and last[1] is docks:  # a standing robot: asked every physics step
            return last[2]
        found = next((d.name for d in docks if d.contact(Pose2D(*pose), self._charger)), None)
        self._docked_at = (pose, docks, found)
        return found

    def axis_state(self) -> AxisState:
        return self._axis.state(self._time)

    def axis_move_to(self, height: float) -> bool:
        """Move the tablet carriage to ``height`` [m] (clamped); False (fault 'not homed') before homing."""
        return self._axis.move_to(height)

    def axis_home(self) -> None:
        self._axis.home()

    def axis_stop(self) -> None:
        self._axis.stop()

    def truth_snapshot(self) -> dict:
        """Ground truth for tests and the simulation API: robot pose, persons and object parts."""
        x, y, th = self._drive.pose
        return {
            "robot": {"x": x, "y": y, "theta": th},
            "persons": [p.as_dict() for p in self.world.persons],
            "objects": [o.as_dict() for o in self.world.objects],
        }
