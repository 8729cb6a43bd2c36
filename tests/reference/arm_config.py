"""The arm DOC configuration (sections `arm`, `limits`, `costs` of config/arm.yaml).

Read independently of the Rust loader; a missing, non-numeric or out-of-range field gets an
InputError that names it. Also the number/vector checks used for the JSON requests.
"""

import numpy as np
import yaml

COST_NAMES = (
    "joint_velocity",
    "joint_acceleration",
    "distance_to_bar",
    "ee_velocity",
    "ee_acceleration",
    "torque",
    "power",
)
ARM_FIELDS = ("l1", "l2", "m1", "m2", "lc1", "lc2", "i1", "i2", "g")
LIMIT_FIELDS = ("q_min", "q_max", "tau_min", "tau_max")


class InputError(Exception):
    """Bad input (config or request); the message names the offending field."""


def as_number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}: expected a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise InputError(f"{where}: must be finite, got {value}")
    return value


def as_vector(value, length, where):
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise InputError(f"{where}: expected a list of {length} numbers, got {value!r}")
    return [as_number(v, f"{where}[{k}]") for k, v in enumerate(value)]


def as_section(doc, name, path):
    if not isinstance(doc, dict) or name not in doc:
        raise InputError(f"{path}: missing section '{name}'")
    section = doc[name]
    if not isinstance(section, dict):
        raise InputError(f"{path}: section '{name}' must be a mapping")
    return section


def load_config(path):
    """Reads arm parameters, limits and cost scales; returns a plain dict."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise InputError(f"config {path}: cannot read: {e}") from e
    except yaml.YAMLError as e:
        raise InputError(f"config {path}: invalid YAML: {e}") from e
    arm_sec = as_section(doc, "arm", path)
    lim_sec = as_section(doc, "limits", path)
    cost_sec = as_section(doc, "costs", path)
    arm = {}
    for name in ARM_FIELDS:
        if name not in arm_sec:
            raise InputError(f"config {path}: missing field arm.{name}")
        arm[name] = as_number(arm_sec[name], f"config {path}: arm.{name}")
        if arm[name] <= 0.0:
            raise InputError(f"config {path}: arm.{name} must be positive")
    limits = {}
    for name in LIMIT_FIELDS:
        if name not in lim_sec:
            raise InputError(f"config {path}: missing field limits.{name}")
        limits[name] = np.array(as_vector(lim_sec[name], 2, f"config {path}: limits.{name}"))
    for lo, hi in (("q_min", "q_max"), ("tau_min", "tau_max")):
        if np.any(limits[lo] >= limits[hi]):
            raise InputError(f"config {path}: limits.{lo} must be below limits.{hi}")
    unknown = sorted(set(cost_sec) - set(COST_NAMES))
    if unknown:
        raise InputError(f"config {path}: unknown cost name(s) in costs: {unknown}")
    scales = []
    for name in COST_NAMES:
        if name not in cost_sec:
            raise InputError(f"config {path}: missing field costs.{name}")
        scale = as_number(cost_sec[name], f"config {path}: costs.{name}")
        if scale <= 0.0:
            raise InputError(f"config {path}: costs.{name} must be positive")
        scales.append(scale)
    return {"arm": arm, "limits": limits, "scales": np.array(scales)}
