"""Rope measurement files (calibrate-rope's input): a user's ruler, pin and scale readings.

Units are in the field names (cm, mm, g, N, degrees), as read off a ruler, a protractor and a
kitchen scale; docs/twin.md, "Calibrating the rope", says how to take each. Every section is
optional (a setting with no measurement keeps the twin's default), but at least one is given.
Errors name FILE:LINE of the offending value; pydantic checks the fields.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from bt_gasket.backends.mujoco.param_files import line_of
from bt_gasket.errors import ConfigError

__all__ = ["Droop", "Measurements", "PinBend", "PressIn", "RopeSize", "load_measurements",
           "parse_measurements"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RopeSize(_Strict):
    """A length of the rope on the ruler and the kitchen scale: its weight per metre (which,
    over the twin's gasket length, sets rope.mass; the droop depends on it)."""

    length_cm: float = Field(gt=0, le=500)
    mass_g: float = Field(gt=0, le=5000)


class Droop(_Strict):
    """A level-clamped overhang and the drop of its tip below the clamp's level."""

    overhang_cm: float = Field(gt=0, le=60)
    drop_cm: float = Field(gt=0)

    @field_validator("drop_cm")
    @classmethod
    def _below(cls, drop: float, info: ValidationInfo) -> float:
        overhang = info.data.get("overhang_cm")
        if overhang is not None and drop >= overhang:
            raise ValueError(f"drop_cm {drop:g} must be less than overhang_cm {overhang:g} "
                             "(the tip cannot fall further than its length)")
        return drop


class PinBend(_Strict):
    """The bend kept after wrapping the rope round a pin, holding it, and letting go."""

    pin_diameter_mm: float = Field(12.7, gt=0, le=100)
    bend_deg: float = Field(106.0, gt=0, le=180)
    hold_s: float = Field(5.0, gt=0)
    residual_deg: float = Field(ge=0, description="the bend left once it stopped moving; 0: "
                                "it sprang back straight (an elastic rope)")

    @field_validator("residual_deg")
    @classmethod
    def _kept(cls, residual: float, info: ValidationInfo) -> float:
        bend = info.data.get("bend_deg")
        if bend is not None and residual >= bend:
            raise ValueError(f"residual_deg {residual:g} must be less than bend_deg {bend:g} "
                             "(a rope keeps less than it was bent)")
        return residual


class PressIn(_Strict):
    """The steady force on the scale while a straight piece slides into a printed groove."""

    groove_width_mm: float = Field(12.7, gt=0, le=50)
    piece_length_cm: float = Field(10.0, gt=0, le=30)
    force_n: float = Field(gt=0, le=200)


class Measurements(_Strict):
    """What a measurement file holds."""

    rope: RopeSize | None = None
    droop: list[Droop] | None = Field(None, min_length=2, description="two or more overhangs "
                                      "(three recommended), each a different length")
    pin_bend: PinBend | None = None
    press_in: PressIn | None = None

    @model_validator(mode="after")
    def _some(self) -> Measurements:
        if not (self.droop or self.pin_bend or self.press_in):
            raise ValueError("nothing to fit: give at least one of `droop`, `pin_bend`, "
                             "`press_in`")
        if self.droop:
            lengths = [d.overhang_cm for d in self.droop]
            if len(set(lengths)) != len(lengths):
                raise ValueError("each droop needs a different overhang_cm (got "
                                 f"{', '.join(f'{v:g}' for v in lengths)})")
        return self


def load_measurements(path: str | Path) -> Measurements:
    """The readings in a measurement file; ConfigError at FILE:LINE when it is bad."""
    file = Path(path)
    if not file.is_file():
        raise ConfigError(f"{file}: no such measurement file")
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{file}: cannot read the measurement file: {exc}") from None
    return parse_measurements(text, str(file))


def parse_measurements(text: str, file: str = "<measurements>") -> Measurements:
    """The validated readings of measurement-file text."""
    from bt_gasket.errors import TreeError
    from bt_gasket.tree.source import parse_yaml  # the line-marking loader of tree files

    try:
        data, mark = parse_yaml(text, file)
    except TreeError as exc:
        message = exc.message.replace("a tree file needs at least `root:`",
                                      "a measurement file needs `droop:`, `pin_bend:` or "
                                      "`press_in:`")
        raise ConfigError(f"{file}:{exc.line}: {message}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{file}:{mark.line}: a measurement file is a mapping (droop:, "
                          "pin_bend:, press_in:)")
    try:
        return Measurements.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        message = err["msg"].removeprefix("Value error, ")
        raise ConfigError(f"{file}:{line_of(data, err['loc'], mark.line)}: "
                          f"{where + ': ' if where else ''}{message}") from None
