"""
Frozen-dataclass settings: the one source of truth for every component's parameters.

A component's configuration is a frozen dataclass whose fields are made with :func:`setting`,
carrying a description and an allowed range. ``remove_nav.params`` turns the same fields into
declared ROS parameters with descriptors, and ``config/remove_nav.yaml`` mirrors them; a test
checks the three agree.
"""

import dataclasses
import math
import typing
from typing import Any, Mapping


class ConfigError(ValueError):
    """A configuration value or file that cannot be used, with a message naming what is wrong."""


def setting(default, description, *, low=None, high=None, choices=None, read_only=False):
    """
    Declare one setting of a :class:`Settings` dataclass.

    :param default: the default value; its type is the setting's type.
    :param description: one sentence with the unit, shown in ``ros2 param describe``.
    :param low: inclusive lower bound for numbers, or None.
    :param high: inclusive upper bound for numbers, or None.
    :param choices: allowed values for strings, or None.
    :param read_only: True when the value only takes effect at start-up.
    """
    meta = {'description': description, 'low': low, 'high': high, 'choices': choices,
            'read_only': read_only}
    if isinstance(default, Settings):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _type_name(value):
    return {bool: 'a boolean', int: 'an integer', float: 'a number', str: 'a string'}.get(
        type(value), type(value).__name__)


class Settings:
    """
    Mixin for frozen dataclasses of settings: validates every field on construction.

    Errors name the class, the field, the bad value and what was expected, e.g.
    ``CostmapConfig.resolution must be in [0.01, 1.0], got 5.0``.
    """

    def __post_init__(self):
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            where = f'{type(self).__name__}.{f.name}'
            expected = hints.get(f.name)
            if expected is float and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
                value = float(value)
            if expected in (bool, int, float, str) and (
                    not isinstance(value, expected)
                    or (expected is int and isinstance(value, bool))):
                raise ConfigError(
                    f'{where} must be {_type_name(expected())}, got {value!r}')
            if expected is float and not math.isfinite(value):
                raise ConfigError(f'{where} must be finite, got {value!r}')
            low, high = f.metadata.get('low'), f.metadata.get('high')
            if low is not None and value < low or high is not None and value > high:
                lo = '-inf' if low is None else low
                hi = 'inf' if high is None else high
                raise ConfigError(f'{where} must be in [{lo}, {hi}], got {value!r}')
            choices = f.metadata.get('choices')
            if choices is not None and value not in choices:
                raise ConfigError(f'{where} must be one of {list(choices)}, got {value!r}')
        self.check()

    def check(self):
        """Cross-field checks; override and raise :class:`ConfigError`."""

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], source: str = ''):
        """
        Build from a (possibly nested) mapping such as a YAML ``ros__parameters`` block.

        Unknown keys are an error, so a typo in a parameter file is not silently ignored.

        :param source: where the mapping came from, used in error messages.
        """
        prefix = f'{source}: ' if source else ''
        if not isinstance(mapping, Mapping):
            raise ConfigError(f'{prefix}{cls.__name__} expects a mapping, got {mapping!r}')
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(mapping) - set(fields))
        if unknown:
            raise ConfigError(
                f'{prefix}unknown {cls.__name__} setting(s) {unknown}; '
                f'known: {sorted(fields)}')
        values = {}
        for name, value in mapping.items():
            default = fields[name].default_factory() \
                if fields[name].default_factory is not dataclasses.MISSING \
                else fields[name].default
            if isinstance(default, Settings):
                value = default.replace_from(value, f'{source}{"." if source else ""}{name}')
            values[name] = value
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f'{prefix}{exc}') from None

    def replace_from(self, mapping: Mapping[str, Any], source: str = ''):
        """Return a copy with the settings of ``mapping`` (nested, as in YAML) replaced."""
        prefix = f'{source}: ' if source else ''
        if not isinstance(mapping, Mapping):
            raise ConfigError(f'{prefix}{type(self).__name__} expects a mapping, got '
                              f'{mapping!r}')
        merged = self.to_mapping()
        unknown = sorted(set(mapping) - set(merged))
        if unknown:
            raise ConfigError(f'{prefix}unknown {type(self).__name__} setting(s) {unknown}; '
                              f'known: {sorted(merged)}')

        def merge(base, extra):
            out = dict(base)
            for key, value in extra.items():
                out[key] = merge(base[key], value) if isinstance(base[key], dict) and \
                    isinstance(value, Mapping) else value
            return out
        return type(self).from_mapping(merge(merged, mapping), source)

    def to_mapping(self):
        """Nested plain dict of the settings (the shape of a YAML parameter block)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.to_mapping() if isinstance(value, Settings) else value
        return out


def _default(f):
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def flat_fields(cls, prefix='', defaults=None):
    """
    Yield ``(dotted_name, field, default)`` for every leaf setting of a settings class.

    Nested settings become dotted names, as ROS parameters nested in YAML do; a nested
    field's defaults are those of the instance it defaults to, not of its class.

    :param defaults: an instance whose values are the defaults (internal, for nesting).
    """
    for f in dataclasses.fields(cls):
        default = getattr(defaults, f.name) if defaults is not None else _default(f)
        if isinstance(default, Settings):
            yield from flat_fields(type(default), f'{prefix}{f.name}.', default)
        else:
            yield f'{prefix}{f.name}', f, default


def from_flat(cls, values: Mapping[str, Any], prefix='', defaults=None):
    """Build a settings instance from dotted names (the inverse of :func:`flat_fields`)."""
    kwargs = {}
    for f in dataclasses.fields(cls):
        default = getattr(defaults, f.name) if defaults is not None else _default(f)
        name = f'{prefix}{f.name}'
        if isinstance(default, Settings):
            kwargs[f.name] = from_flat(type(default), values, f'{name}.', default)
        elif name in values:
            kwargs[f.name] = values[name]
        elif defaults is not None:
            kwargs[f.name] = default
    return cls(**kwargs)
