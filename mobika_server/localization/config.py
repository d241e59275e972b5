"""[localization]: the EKF's rates, noise, gate and quality thresholds, with its matcher's and relocalizer's sections."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from ..config_base import Section
from .relocalization import RelocalizationConfig
from .scan_matcher import ScanMatcherConfig


class LocalizationConfig(Section):
    """Options of the EKF localizer ([localization]); the matcher's own under [localization.matcher]."""

    alpha1: float = Field(
        0.02, ge=0.0, le=10.0, description="[rad^2/rad] heading variance per radian turned (Thrun's alpha1)"
    )
    alpha2: float = Field(
        0.002, ge=0.0, le=10.0, description="[rad^2/m] heading variance per metre driven (Thrun's alpha2)"
    )
    alpha3: float = Field(
        0.001, ge=0.0, le=10.0, description="[m^2/m] travel variance per metre driven (Thrun's alpha3)"
    )
    alpha4: float = Field(
        0.0005, ge=0.0, le=10.0, description="[m^2/rad] travel variance per radian turned (Thrun's alpha4)"
    )
    match_rate: float = Field(5.0, gt=0.0, le=50.0, description="[Hz] scan corrections at most this often")
    still_match_rate: float = Field(
        1.0, gt=0.0, le=50.0,
        description="[Hz] corrections while standing with a confirmed, agreeing pose (AMCL's update_min_d idea): "
        "no odometry motion since the last correction and a velocity that would not reach still_distance / "
        "still_angle within 1 / still_match_rate; moving or turning, match_rate",
    )
    still_distance: float = Field(
        0.01, ge=0.0, le=1.0, description="[m] odometry travel since the last correction below which the robot stands"
    )
    still_angle: float = Field(
        0.01, ge=0.0, le=1.0, description="[rad] odometry turn since the last correction below which the robot stands"
    )
    gate_chi2: float = Field(
        11.34, gt=0.0, le=1000.0, description="Mahalanobis gate on d^2 (chi^2, 3 dof: 11.34 = 99 %, 7.81 = 95 %)"
    )
    ok_consistency: float = Field(
        0.9, ge=0.0, le=1.0, description="share of beams on mapped structure that agree, above which a match is good"
    )
    min_consistency: float = Field(
        0.85, ge=0.0, le=1.0, description="below this share a match is evidence against the pose (not fused)"
    )
    min_structure_beams: int = Field(
        20, ge=1, le=2048, description="fewer beams that should see mapped structure: no evidence either way"
    )
    through_margin: float = Field(
        0.3, gt=0.0, le=5.0, description="[m] a beam this far beyond the first mapped wall on its ray passes through it"
    )
    degraded_sigma_xy: float = Field(0.1, gt=0.0, le=10.0, description="[m] position std dev above which: degraded")
    degraded_sigma_theta: float = Field(
        0.1, gt=0.0, le=math.pi, description="[rad] heading std dev above which: degraded"
    )
    lost_sigma_xy: float = Field(0.5, gt=0.0, le=100.0, description="[m] position std dev above which: lost")
    lost_matches: int = Field(
        5, ge=1, le=100, description="corrections in a row that contradict the map (no good one between) before: lost"
    )
    recover_matches: int = Field(3, ge=1, le=100, description="consecutive good corrections that end: lost")
    odometry_history: float = Field(
        2.0, ge=0.0, le=30.0, description="[s] odometry kept to match a scan at the pose of its own stamp"
    )
    ignore_persons: bool = Field(
        True, description="scan beams ending on a tracked person's body (localization/person_mask.py) are left out "
        "of the scan match, the map check and the global search: a person is not the map"
    )
    ignore_persons_hold: float = Field(
        60.0, ge=0.0, le=3600.0, description="[s] a person's body stays left out this long after the detector last "
        "reported them, where it saw them last (the camera sees ahead, the lidar all around)"
    )
    initial_sigma_xy: float = Field(0.1, gt=0.0, le=10.0, description="[m] position std dev after set_pose")
    initial_sigma_theta: float = Field(0.1, gt=0.0, le=math.pi, description="[rad] heading std dev after set_pose")
    matcher: ScanMatcherConfig = ScanMatcherConfig()
    relocalization: RelocalizationConfig = RelocalizationConfig()

    @model_validator(mode="after")
    def _ordered(self) -> LocalizationConfig:
        if self.min_consistency > self.ok_consistency:
            raise ValueError("min_consistency must not exceed ok_consistency")
        if self.degraded_sigma_xy >= self.lost_sigma_xy:
            raise ValueError("degraded_sigma_xy must be below lost_sigma_xy")
        return self

    def initial_covariance(self) -> np.ndarray:
        """Diagonal covariance [m^2, m^2, rad^2] of a declared pose."""
        return np.diag([self.initial_sigma_xy**2, self.initial_sigma_xy**2, self.initial_sigma_theta**2])
