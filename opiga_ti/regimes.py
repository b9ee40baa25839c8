"""The two regimes a run can be in, and the calibrated profile the paper regime loads.

- ``ideal``: the model as built: objects always recognised, continuous headings. Robots
  find everything within a minute.
- ``paper``: the paper's compass headings (Table 5) and the recognition rate fitted by
  ``python -m opiga_ti.calibrate`` on one target, Table 2's OPI-GA mean at 20 s (RN, 10
  robots), read from a profile (``opiga_ti/profiles/paper.toml`` unless another is named).

A regime only sets ``robot.headings`` and ``robot.recognition_per_s``; a config file or
Python can still set either afterwards.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .config import HEADINGS, SimConfig
from .errors import ConfigError
from .values import read_toml

REGIMES = ("paper", "ideal")
PROFILE_PATH = Path(__file__).resolve().parent / "profiles" / "paper.toml"
PROFILE_KEYS = {  # key -> type, every key a profile must hold
    "recognition_per_s": float,
    "headings": str,
    "target_collected": float,
    "achieved_mean": float,
    "achieved_se": float,
    "achieved_stdev": float,
    "paper_stdev": float,
    "fit_trials": int,
    "check_trials": int,
    "duration_s": float,
    "date": str,
    "code_revision": str,
}


def check_regime(regime: str) -> str:
    if regime not in REGIMES:
        raise ConfigError(f"unknown regime {regime!r}; choose one of {', '.join(REGIMES)}")
    return regime


def load_profile(path=None) -> dict:
    """The profile's values (`PROFILE_KEYS`), checked; ConfigError if unusable."""
    path = Path(path or PROFILE_PATH)
    data = read_toml(path, "profile", "; run python -m opiga_ti.calibrate")
    profile = data.get("profile")
    if not isinstance(profile, dict):
        raise ConfigError(f"profile {path} has no [profile] table")
    for key, kind in PROFILE_KEYS.items():
        value = profile.get(key)
        number = kind is float and isinstance(value, int) and not isinstance(value, bool)
        if not (type(value) is kind or number):
            raise ConfigError(f"profile {path}: {key} must be a {kind.__name__}, got {value!r}")
    p = profile["recognition_per_s"]
    if not (math.isfinite(p) and 0.0 <= p <= 1.0):
        raise ConfigError(f"profile {path}: recognition_per_s must lie in [0, 1], got {p!r}")
    if profile["headings"] not in HEADINGS:
        raise ConfigError(f"profile {path}: headings must be one of {', '.join(HEADINGS)}")
    return {**profile, "path": str(path)}


def robot_settings(regime: str, profile_path=None) -> dict:
    """The `[robot]` values a regime sets: none for ideal, the profile's for paper."""
    if check_regime(regime) == "ideal":
        if profile_path is not None:
            raise ConfigError("a profile sets the paper regime's knob; it needs regime paper")
        return {"headings": "continuous", "recognition_per_s": 1.0}
    profile = load_profile(profile_path)
    return {"headings": profile["headings"], "recognition_per_s": profile["recognition_per_s"]}


def in_regime(config: SimConfig, regime: str, profile_path=None) -> SimConfig:
    """`config` with the regime's robot settings."""
    robot = dataclasses.replace(config.robot, **robot_settings(regime, profile_path))
    return config.replace(robot=robot)
