"""Rules that turn meta parameters into the DMP's start and goal (the TDMP's landmarks).

``"goal"``
    Meta parameters named ``goal_<axis>`` are the goal's coordinates on that axis, where
    ``<axis>`` is a column name of the typical trajectory, unit included (``goal_x_m`` sets
    axis ``x_m``). Axes no meta parameter names keep the typical goal's coordinate; the start
    is the typical start. Meta parameters of other names are allowed (they reach the forward
    model, not the landmarks).

``"cylindrical"``
    The goal in cylindrical coordinates about the z axis, as the throw's endpoint
    (R_m, beta_deg, h_m): radius, azimuth (from the x axis, counter-clockwise seen from
    above) and height. Needs a 3-D typical trajectory whose axes are x, y, z (in this
    order). The meta names are given in the task file as
    ``landmarks = {rule = "cylindrical", radius = "R_m", azimuth = "beta_deg", height = "h_m"}``;
    ``height`` may be left out (the typical goal's height is kept). ``start = "fixed"``
    (default, as the throw) keeps the typical start; ``start = "rotate"`` turns the typical
    start about z by the goal's azimuth minus the typical goal's.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .._validation import as_float_array
from ..errors import ValidationError
from .spaces import ParameterSpace, unit_of

__all__ = ["LANDMARK_RULES", "LandmarkRule", "GoalRule", "CylindricalRule", "make_rule"]

LANDMARK_RULES: tuple[str, ...] = ("goal", "cylindrical")


class LandmarkRule:
    """Base: ``landmarks(meta_si) -> (start, goal)`` and a JSON record."""

    rule: str = ""

    def _typical_point(self, value: Any, name: str, axes: tuple[str, ...]) -> np.ndarray:
        """``typical_start``/``typical_goal`` as a finite float array (D,), one value per axis (a copy)."""
        # strings and bools (also one among numbers) are refused, not cast
        arr = as_float_array(value, f"landmark rule {self.rule!r}: {name}")
        if arr.shape != (len(axes),):
            raise ValidationError(f"landmark rule {self.rule!r}: {name} must have shape ({len(axes)},), one value "
                                  f"per typical axis ({', '.join(axes)}), got shape {arr.shape}")
        return arr.copy()

    def landmarks(self, meta_si: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def to_record(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


class GoalRule(LandmarkRule):
    """``goal_<axis>`` meta parameters are goal coordinates (module docstring).

    Parameters
    ----------
    meta_space : ParameterSpace
    axes : tuple of str
        Typical trajectory's axis names.
    typical_start, typical_goal : ndarray, shape (D,)
        SI.
    """

    rule = "goal"

    def __init__(self, meta_space: ParameterSpace, axes: tuple[str, ...], typical_start: np.ndarray,
                 typical_goal: np.ndarray) -> None:
        self._start = self._typical_point(typical_start, "typical_start", axes)
        self._goal = self._typical_point(typical_goal, "typical_goal", axes)
        self._pairs: list[tuple[int, int]] = []  # (meta index, axis index)
        for j, name in enumerate(meta_space.names):
            if not name.startswith("goal_"):
                continue
            axis = name[len("goal_"):]
            if axis not in axes:
                raise ValidationError(
                    f"meta parameter {name} names axis {axis!r}, which the typical trajectory does not have "
                    f"(its axes: {', '.join(axes)})"
                )
            self._pairs.append((j, axes.index(axis)))
        if not self._pairs:
            raise ValidationError(
                f"landmark rule 'goal' needs meta parameters named goal_<axis> (axes: {', '.join(axes)}); "
                f"got {', '.join(meta_space.names)}"
            )

    def landmarks(self, meta_si: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        goal = self._goal.copy()
        for j, d in self._pairs:
            goal[d] = meta_si[j]
        return self._start.copy(), goal

    def to_record(self) -> dict[str, Any]:
        return {"rule": "goal"}


class CylindricalRule(LandmarkRule):
    """Goal from (radius, azimuth, height) about z (module docstring)."""

    rule = "cylindrical"

    def __init__(self, meta_space: ParameterSpace, axes: tuple[str, ...], typical_start: np.ndarray,
                 typical_goal: np.ndarray, radius: str, azimuth: str, height: str | None = None,
                 start: str = "fixed") -> None:
        if len(axes) != 3 or [a.split("_")[0] for a in axes] != ["x", "y", "z"]:
            raise ValidationError(f"landmark rule 'cylindrical' needs typical axes x, y, z (in that order), got {', '.join(axes)}")
        # the goal is (R cos az, R sin az, h) in the axes' units: angle axes (x_deg) would take
        # a radius in metres as degrees
        not_lengths = [a for a in axes if unit_of(a).kind != "length"]
        if not_lengths:
            raise ValidationError(f"landmark rule 'cylindrical' needs typical axes that are lengths (x_m, y_m, z_m), "
                                  f"got {', '.join(not_lengths)}")
        for role, name, kind in (("radius", radius, "length"), ("azimuth", azimuth, "angle"), ("height", height, "length")):
            if name is None:
                continue
            if name not in meta_space.names:
                raise ValidationError(f"landmark rule 'cylindrical': {role} = {name!r} is not a meta parameter "
                                      f"({', '.join(meta_space.names)})")
            if unit_of(name).kind != kind:
                raise ValidationError(f"landmark rule 'cylindrical': {role} {name!r} must be a {kind}")
        if start not in ("fixed", "rotate"):
            raise ValidationError(f"landmark rule 'cylindrical': start must be 'fixed' or 'rotate', got {start!r}")
        names = meta_space.names
        self._idx = (names.index(radius), names.index(azimuth), None if height is None else names.index(height))
        self._names = {"radius": radius, "azimuth": azimuth, "height": height, "start": start}
        self._start = self._typical_point(typical_start, "typical_start", axes)
        self._goal = self._typical_point(typical_goal, "typical_goal", axes)
        self._typical_azimuth = float(np.arctan2(self._goal[1], self._goal[0]))

    def landmarks(self, meta_si: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ir, ia, ih = self._idx
        R, az = float(meta_si[ir]), float(meta_si[ia])
        h = self._goal[2] if ih is None else float(meta_si[ih])
        goal = np.array([R * np.cos(az), R * np.sin(az), h])
        start = self._start.copy()
        if self._names["start"] == "rotate":
            d = az - self._typical_azimuth
            c, s = np.cos(d), np.sin(d)
            start[:2] = (c * start[0] - s * start[1], s * start[0] + c * start[1])
        return start, goal

    def to_record(self) -> dict[str, Any]:
        rec = {"rule": "cylindrical", **{k: v for k, v in self._names.items() if v is not None}}
        return rec


def make_rule(spec: str | Mapping[str, Any], meta_space: ParameterSpace, axes: tuple[str, ...],
              typical_start: np.ndarray, typical_goal: np.ndarray) -> LandmarkRule:
    """Build a rule from a task file's ``landmarks`` value (a name, or a table with ``rule``).

    Raises
    ------
    ValidationError
        Unknown rule (naming the known ones), unknown keys, or names that do not fit.
    """
    if isinstance(spec, str):
        opts: dict[str, Any] = {}
        rule = spec
    elif isinstance(spec, Mapping):
        opts = dict(spec)
        rule = opts.pop("rule", None)
    else:
        raise ValidationError(f"landmarks must be a rule name or a table with 'rule', got {spec!r}")
    if rule not in LANDMARK_RULES:
        raise ValidationError(f"unknown landmark rule {rule!r}; known: {', '.join(LANDMARK_RULES)}")
    if rule == "goal":
        if opts:
            raise ValidationError(f"landmark rule 'goal' takes no options, got {sorted(opts)}")
        return GoalRule(meta_space, axes, typical_start, typical_goal)
    allowed = {"radius", "azimuth", "height", "start"}
    extra = sorted(set(opts) - allowed)
    if extra:
        raise ValidationError(f"landmark rule 'cylindrical': unknown key(s) {extra}; allowed: {sorted(allowed)}")
    for key in ("radius", "azimuth"):
        if key not in opts:
            raise ValidationError(f"landmark rule 'cylindrical' needs {key} = \"<meta name>\" "
                                  "(e.g. landmarks = {rule = \"cylindrical\", radius = \"R_m\", azimuth = \"beta_deg\", height = \"h_m\"})")
    return CylindricalRule(meta_space, axes, typical_start, typical_goal, **opts)
