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

    def mapping(self, value: Any, name: str | None, allowed: Iterable[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(name, f"must be a mapping, not {type(value).__name__}")
        allowed = set(allowed)
        for key in value:
            if key not in allowed:
                where = f"{name}.{key}" if name else str(key)
                raise self.fail(where, f"unknown field (known: {', '.join(sorted(allowed))})")
        return value

    def sequence(self, value: Any, name: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(name, f"must be a list, not {type(value).__name__}")
        return value

    def required(self, value: Mapping[str, Any], key: str, name: str | None) -> Any:
        if key not in value:
            raise self.fail(f"{name}.{key}" if name else key, "missing")
        return value[key]

    def number(
        self, value: Any, name: str, low: float | None = None, high: float | None = None
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
            raise self.fail(name, f"must be a number, not {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
            raise self.fail(name, f"must be within {bounds}, not {value!r}")
        return float(value)

    def integer(self, value: Any, name: str, low: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"must be an integer, not {value!r}")
        if low is not None and value < low:
            raise self.fail(name, f"must be ≥ {low}, not {value!r}")
        return value

    def boolean(self, value: Any, name: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(name, f"must be true or false, not {value!r}")
        return value

    def text(self, value: Any, name: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(name, f"must be a non-empty string, not {value!r}")
        return value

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
