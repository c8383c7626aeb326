"""Reading YAML from outside: a strict loader and typed field readers.

Every error is an `InputError` that names the file and the dotted field, so that scenario
files, fault files and the daemon's config all fail the same clear way.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from asv_agent.errors import InputError


class StrictYamlLoader(yaml.SafeLoader):
    """A safe loader that refuses a key given twice (plain PyYAML keeps the last silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice", key_node.start_mark
                )
            if isinstance(key, str):
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml_file(path: str | Path) -> object:
    """Parse a YAML file strictly; unreadable, non-UTF-8 or invalid YAML is an InputError."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(source, f"cannot read the file ({error.strerror or error})") from None
    except UnicodeDecodeError:
        raise InputError(source, "not UTF-8 text") from None
    try:
        return yaml.load(text, Loader=StrictYamlLoader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(error, "problem", None) or str(error)
        raise InputError(source, f"not valid YAML: {problem}{where}") from None


class FieldReader:
    """Typed readers of parsed YAML values that raise InputError(source, problem, field)."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field_name: str | None, problem: str) -> InputError:
        return InputError(self.source, problem, field_name)

    def unknown(self, field_name: str, allowed: tuple[str, ...]) -> InputError:
        """The error for a key that a mapping does not allow (a subclass may word it its way)."""
        return self.fail(field_name, f"unknown field (known: {', '.join(sorted(allowed))})")

    def out_of_range(
        self, field_name: str, value: float, low: float | None, high: float | None
    ) -> InputError:
        """The error for a number outside [low, high] (a subclass may word it its way)."""
        bounds = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
        return self.fail(field_name, f"must be within {bounds}, not {value!r}")

    def mapping(self, value: Any, name: str | None, allowed: Iterable[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(name, f"must be a mapping, not {type(value).__name__}")
        allowed = tuple(allowed)
        for key in value:
            if key not in allowed:
                raise self.unknown(f"{name}.{key}" if name else str(key), allowed)
        return value

    def sequence(self, value: Any, name: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(name, f"must be a list, not {type(value).__name__}")
        return value

    def required(self, value: Mapping[str, Any], key: str, name: str | None) -> Any:
        if key not in value:
            raise self.fail(f"{name}.{key}" if name else key, "missing")
        return value[key]

    @staticmethod
    def optional(value: Mapping[str, Any], key: str, default: Any = None) -> Any:
        """`value[key]`, or `default` where the key is absent or null."""
        found = value.get(key)
        return default if found is None else found

    def only_with(
        self, value: Mapping[str, Any], key: str, needed: str, name: str | None = None
    ) -> None:
        """Refuse `key` where the key it needs is absent or null."""
        if key in value and value.get(needed) is None:
            where = f"{name}.{key}" if name else key
            raise self.fail(where, f"only applies together with '{needed}'")

    def number(
        self,
        value: Any,
        name: str,
        low: float | None = None,
        high: float | None = None,
        *,
        above: float | None = None,
        finite: bool = False,
    ) -> float:
        """A number within [low, high], and > `above` if given; `finite` also refuses ±inf."""
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
            raise self.fail(name, f"must be a number, not {value!r}")
        if finite and math.isinf(value):
            raise self.fail(name, f"must be a finite number, not {value!r}")
        if above is not None and value <= above:
            raise self.fail(name, f"must be > {above:g}, not {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            raise self.out_of_range(name, value, low, high)
        return float(value)

    def integer(
        self, value: Any, name: str, low: int | None = None, high: int | None = None
    ) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"must be an integer, not {value!r}")
        if low is not None and value < low:
            raise self.fail(name, f"must be ≥ {low}, not {value!r}")
        if high is not None and value > high:
            raise self.fail(name, f"must be ≤ {high}, not {value!r}")
        return value

    def boolean(self, value: Any, name: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(name, f"must be true or false, not {value!r}")
        return value

    def text(self, value: Any, name: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(name, f"must be a non-empty string, not {value!r}")
        return value

    def path(self, value: Any, name: str, base_dir: Path) -> Path:
        """A non-empty string naming a file or folder, resolved against `base_dir`."""
        return (base_dir / self.text(value, name)).resolve()

    def choice(self, value: Any, name: str, choices: tuple[str, ...]) -> str:
        if value not in choices:
            raise self.fail(name, f"must be one of {', '.join(choices)}, not {value!r}")
        return value

    def pair(self, value: Any, name: str) -> list[Any]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(name, f"must be a list of two numbers, not {value!r}")
        return value

    def latlon(self, value: Any, name: str) -> tuple[float, float]:
        lat, lon = self.pair(value, name)
        return (
            self.number(lat, f"{name}[0]", low=-90.0, high=90.0),
            self.number(lon, f"{name}[1]", low=-180.0, high=180.0),
        )
