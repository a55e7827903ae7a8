"""Twin-parameter files (`--twin-params rope.yaml`): dotted settings read into overrides.

A file holds `twin_params:`, a mapping from a dotted name of params.py (`rope.young`) to a
number, or to `{value: N, ...}` with the fit's provenance (what `bt-gasket calibrate-rope`
writes: the measurement it was fitted to and the residual). It feeds the same overrides as
`--twin-param KEY=VALUE`, which wins over it. Errors name FILE:LINE; the line-marking YAML
reader is the tree language's (bt_gasket.tree.source), imported lazily, as channel files do.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channel_files import line_of

__all__ = ["FittedSetting", "TwinParamsFile", "dump_twin_params", "line_of",
           "load_twin_params", "parse_twin_params"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FittedSetting(_Strict):
    """One setting with where it came from (calibrate-rope's output)."""

    value: float
    fitted_to: str | None = Field(None, description="the measurement it reproduces")
    residual: float | None = Field(None, description="twin minus measurement, at the value")
    residual_unit: str | None = None


class TwinParamsFile(_Strict):
    """What a twin-parameter file holds."""

    source: str | None = Field(None, description="the measurement file it was fitted from")
    twin_params: dict[str, float | FittedSetting] = Field(min_length=1)

    def overrides(self) -> dict[str, float]:
        return {key: s.value if isinstance(s, FittedSetting) else float(s)
                for key, s in self.twin_params.items()}


def load_twin_params(path: str | Path) -> dict[str, float]:
    """The overrides in a twin-parameter file; ConfigError at FILE:LINE when it is bad."""
    file = Path(path)
    if not file.is_file():
        raise ConfigError(f"{file}: no such twin-parameter file")
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{file}: cannot read the twin-parameter file: {exc}") from None
    return parse_twin_params(text, str(file)).overrides()


def parse_twin_params(text: str, file: str = "<twin-params>") -> TwinParamsFile:
    """The validated file; every name and value checked against params.py."""
    from bt_gasket.errors import TreeError
    from bt_gasket.tree.source import parse_yaml  # the line-marking loader of tree files

    try:
        data, mark = parse_yaml(text, file)
    except TreeError as exc:
        message = exc.message.replace("a tree file needs at least `root:`",
                                      "a twin-parameter file needs `twin_params:`")
        raise ConfigError(f"{file}:{exc.line}: {message}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{file}:{mark.line}: a twin-parameter file is a mapping with "
                          "`twin_params:` (dotted name: value)")
    try:
        spec = TwinParamsFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise ConfigError(f"{file}:{line_of(data, err['loc'], mark.line)}: "
                          f"{where + ': ' if where else ''}"
                          f"{err['msg'].removeprefix('Value error, ')}") from None
    for key, value in spec.overrides().items():
        try:
            with_overrides(TwinParams(), {key: value})
        except ValueError as exc:
            line = line_of(data, ("twin_params", key), mark.line)
            raise ConfigError(f"{file}:{line}: {exc}") from None
    return spec


def dump_twin_params(spec: TwinParamsFile, header: str = "") -> str:
    """The file's YAML text (a comment header, then the settings in their given order)."""
    import yaml

    body = yaml.safe_dump(spec.model_dump(exclude_none=True), sort_keys=False,
                          default_flow_style=False, width=100)
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    return "\n".join([*lines, body]) if lines else body
