"""Template files: TOML under ``models/tasks/``, validated on load (DESIGN section 4).

Layout (every field checked; errors name the file, the field and what is valid)::

    name = "hat"                       # must equal the file's stem
    description = "..."
    tolerance = [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05]   # optional default

    [[goals]]
    name = "above the head"
    arm = "right"                      # Baxter's gripper: left | right
    part = "head"                      # head | torso | left_arm | right_arm
    reference = "upright"              # optional: pose (default) | upright
    position = [0.0, 0.0, 0.10]        # [m] in the part frame
    quat = [0.0, 0.70710678, 0.0, 0.70710678]   # (qx, qy, qz, qw), unit norm
    tolerance = [...]                  # optional if the top level has one

    [posture.seated]                   # optional: how the person holds an arm for the task
    left_arm = { flexion_deg = 50, abduction_deg = 12, elbow_deg = 9 }
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeGuard, TypeVar

import numpy as np

from app.arms import ARMS
from app.body.parts import BODY_PARTS
from app.body.person import ArmPose
from app.errors import ConfigError, UnknownNameError
from app.geometry import Pose
from app.paths import MODELS_DIR
from app.tasks.template import REFERENCES, Template, TemplateGoal
from app.tomlfile import read_toml

TASKS_DIR = MODELS_DIR / "tasks"
TOP_FIELDS = ("name", "description", "tolerance", "posture", "goals")
POSTURES = ("seated", "standing")
ARM_PARTS = ("left_arm", "right_arm")
ARM_FIELDS = ("flexion_deg", "abduction_deg", "elbow_deg")
GOAL_FIELDS = ("name", "arm", "part", "reference", "position", "quat", "tolerance")
QUAT_NORM_TOL = 1e-3  # |1 - |q|| allowed: written to 8 digits, a quaternion is within 1e-8

N = TypeVar("N", bound=str)  # one of a template field's valid names


def list_templates(tasks_dir: Path = TASKS_DIR) -> list[str]:
    """Names of the template files under ``tasks_dir``, sorted."""
    return sorted(p.stem for p in Path(tasks_dir).glob("*.toml"))


def template_path(name_or_path: str | Path, tasks_dir: Path = TASKS_DIR) -> Path:
    """The file of a template given by name ("hat") or by path."""
    s = str(name_or_path)
    if isinstance(name_or_path, Path) or s.endswith(".toml") or "/" in s:
        return Path(name_or_path)
    path = Path(tasks_dir) / f"{s}.toml"
    if not path.is_file():
        raise UnknownNameError("template", s, list_templates(tasks_dir))
    return path


def load_template(name_or_path: str | Path, tasks_dir: Path = TASKS_DIR) -> Template:
    """Read and validate a template; raises ConfigError naming file, field and valid values."""
    path = template_path(name_or_path, tasks_dir)
    f = str(path)
    raw = read_toml(path, "template", ", ".join(list_templates(tasks_dir)))
    return parse_template(raw, f, path.stem)


def parse_template(raw: dict[str, Any], file: str, stem: str | None = None) -> Template:
    """Validate a template already parsed from TOML."""
    _no_unknown(raw, TOP_FIELDS, file, "")
    name = _string(raw, "name", file, "")
    if stem is not None and name != stem:
        raise ConfigError(file, "name", f"is {name!r} but the file is {stem}.toml", f"{stem!r}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(file, "description", "must be a string")
    default_tol = _tolerance(raw["tolerance"], file, "tolerance") if "tolerance" in raw else None
    goals = raw.get("goals")
    if not isinstance(goals, list) or not goals:
        raise ConfigError(file, "goals", "missing or empty", "at least one [[goals]] table")
    parsed = tuple(_goal(g, file, f"goals[{i}]", default_tol) for i, g in enumerate(goals))
    names = [g.name for g in parsed]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ConfigError(file, f"goals[{i}].name", f"{n!r} is used by an earlier goal", "unique names")
    postures = _postures(raw.get("posture", {}), file)
    return Template(name=name, description=description, goals=parsed, postures=postures)


def _postures(raw: Any, file: str) -> tuple[Any, ...]:
    """``[posture.seated] left_arm = {flexion_deg = 50, abduction_deg = 12, elbow_deg = 9}``."""
    if not isinstance(raw, dict):
        raise ConfigError(file, "posture", "must be a table", "[posture.seated] / [posture.standing]")
    _no_unknown(raw, POSTURES, file, "posture.")
    out = []
    for key, arms in raw.items():
        where = f"posture.{key}"
        if not isinstance(arms, dict):
            raise ConfigError(file, where, "must be a table", ", ".join(ARM_PARTS))
        _no_unknown(arms, ARM_PARTS, file, where + ".")
        for part, angles in arms.items():
            if not isinstance(angles, dict):
                raise ConfigError(file, f"{where}.{part}", "must be a table", ", ".join(ARM_FIELDS))
            _no_unknown(angles, ARM_FIELDS, file, f"{where}.{part}.")
            deg = []
            for f in ARM_FIELDS:
                v = angles.get(f)
                if not _is_number(v) or not (0.0 <= float(v) <= 170.0):
                    raise ConfigError(file, f"{where}.{part}.{f}", f"must be 0-170 degrees; got {v!r}")
                deg.append(float(v))
            out.append((key, part, ArmPose(*np.radians(deg).tolist())))
    return tuple(out)


def _goal(g: Any, file: str, where: str, default_tol: np.ndarray | None) -> TemplateGoal:
    if not isinstance(g, dict):
        raise ConfigError(file, where, "must be a table", "[[goals]] with " + ", ".join(GOAL_FIELDS))
    _no_unknown(g, GOAL_FIELDS, file, where + ".")
    name = _string(g, "name", file, where + ".")
    arm = _choice(g, "arm", ARMS, file, where)
    part = _choice(g, "part", BODY_PARTS, file, where)
    reference = _choice(g, "reference", REFERENCES, file, where, default="pose")
    position = _numbers(g, "position", 3, file, where)
    quat = _numbers(g, "quat", 4, file, where)
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise ConfigError(
            file, f"{where}.quat", f"has norm {norm:.4g}, not 1", "a unit quaternion (qx, qy, qz, qw)"
        )
    if "tolerance" in g:
        tol = _tolerance(g["tolerance"], file, f"{where}.tolerance")
    elif default_tol is not None:
        tol = default_tol
    else:
        raise ConfigError(file, f"{where}.tolerance", "missing (and no top-level tolerance)", _TOL_VALID)
    return TemplateGoal(name, arm, part, Pose(position, quat / norm), tol, reference)


_TOL_VALID = "7 positive numbers: x y z [m], qx qy qz qw"


def _no_unknown(table: dict[str, Any], allowed: tuple[str, ...], file: str, prefix: str) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(file, prefix + key, "unknown field", ", ".join(allowed))


def _string(table: dict[str, Any], key: str, file: str, prefix: str) -> str:
    v = table.get(key)
    if not isinstance(v, str) or not v.strip():
        raise ConfigError(file, prefix + key, "missing or empty", "a non-empty string")
    return v


def _choice(
    table: dict[str, Any], key: str, valid: tuple[N, ...], file: str, where: str, default: str | None = None
) -> N:
    v = table.get(key, default)
    for name in valid:
        if name == v:
            return name
    problem = "missing" if v is None else f"{v!r} is not known"
    raise ConfigError(file, f"{where}.{key}", problem, ", ".join(valid))


def _numbers(table: dict[str, Any], key: str, n: int, file: str, where: str) -> np.ndarray:
    field = f"{where}.{key}"
    v = table.get(key)
    if v is None:
        raise ConfigError(file, field, "missing", f"{n} numbers")
    if not isinstance(v, list) or len(v) != n or not all(_is_number(x) for x in v):
        raise ConfigError(file, field, f"must be {n} numbers; got {v!r}", f"{n} numbers")
    a = np.array(v, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ConfigError(file, field, f"must be finite; got {v!r}", f"{n} finite numbers")
    return a


def _tolerance(v: Any, file: str, field: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != 7 or not all(_is_number(x) for x in v):
        raise ConfigError(file, field, f"must be 7 numbers; got {v!r}", _TOL_VALID)
    a = np.array(v, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ConfigError(file, field, f"every value must be positive and finite; got {v!r}", _TOL_VALID)
    return a


def _is_number(x: Any) -> TypeGuard[int | float]:
    return isinstance(x, int | float) and not isinstance(x, bool)
