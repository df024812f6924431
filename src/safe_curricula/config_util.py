"""Helpers to build frozen config dataclasses from plain mappings with field-naming errors."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Mapping, TypeVar

from safe_curricula.errors import ConfigError

T = TypeVar("T")


def build_dataclass(cls: type[T], values: Mapping[str, Any], prefix: str = "") -> T:
    """Instantiate ``cls`` from ``values``, coercing scalars/tuples and naming any bad field.

    Nested dataclass fields accept mappings. Unknown keys, wrong types and the ``ValueError`` raised
    by a dataclass's ``__post_init__`` validation all become :class:`ConfigError`.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"unknown config key '{prefix}{key}' (known: {known})")
        kwargs[key] = coerce(hints[key], value, f"{prefix}{key}")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except FieldError as exc:
        raise ConfigError(f"config key '{prefix}{exc.field}' {exc.message}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix.rstrip('.') or cls.__name__}: {exc}") from None


def coerce(hint: Any, value: Any, name: str) -> Any:
    """Coerce ``value`` to the annotated type ``hint`` (bool/int/float/str/tuple/dataclass/dict)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        return coerce(non_none[0], value, name)
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"config key '{name}' must be a mapping, got {value!r}")
        return build_dataclass(hint, value, prefix=f"{name}.")
    if origin is tuple:
        if isinstance(value, str):
            value = [v for v in value.strip("()[] ").split(",") if v.strip()]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"config key '{name}' must be a list, got {value!r}")
        inner = args[0] if args else Any
        return tuple(coerce(inner, v, name) for v in value)
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"config key '{name}' must be a mapping, got {value!r}")
        return dict(value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
        raise ConfigError(f"config key '{name}' must be true or false, got {value!r}")
    if hint in (int, float):
        if isinstance(value, bool):
            raise ConfigError(f"config key '{name}' must be a number, got {value!r}")
        try:
            number = float(value) if isinstance(value, str) else value
            if hint is int:
                if float(number) != int(float(number)):
                    raise ValueError
                return int(float(number))
            return float(number)
        except (TypeError, ValueError):
            raise ConfigError(f"config key '{name}' must be {hint.__name__}, got {value!r}") from None
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"config key '{name}' must be a string, got {value!r}")
        return value
    return value


def to_plain(obj: Any) -> Any:
    """A dataclass tree as plain dicts/lists (for YAML and hashing)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj


class FieldError(ValueError):
    """A validation failure of one named field (turned into a ConfigError with the full key)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"'{field}' {message}")
        self.field = field
        self.message = message


def check(condition: bool, field: str, message: str) -> None:
    """Raise a :class:`FieldError` naming ``field`` unless ``condition`` holds (for ``__post_init__``)."""
    if not condition:
        raise FieldError(field, message)


def split_spelling(spelling: str, what: str = "curriculum") -> tuple[str, int | None]:
    """``"scg@2"`` -> ``("scg", 2)``; ``"scg"`` -> ``("scg", None)`` (its current revision).

    Curricula and learners are spelled ``NAME@REVISION`` to select a former revision of ``NAME``.
    """
    name, at, revision = spelling.partition("@")
    if not at:
        return name, None
    if not revision.isdigit():
        raise ConfigError(f"{what} '{spelling}': the revision after '@' must be a number, e.g. '{name}@0'")
    return name, int(revision)
