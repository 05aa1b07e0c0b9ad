"""Controllers: who drives the CAVs inside the RSU's service zone.

Each controller class names its typed config (:attr:`Controller.config_type`);
:func:`make_controller` builds it by name from an instance of that config, a plain
mapping (a run's ``config.yaml``) or nothing (the defaults), and
:func:`parse_controller_options` turns ``--controller-option key=value`` strings
(dotted keys reach nested configs: ``planner.min_gap_m=3``) into that mapping,
checked against the config's fields. Controller classes are imported on first use,
so the ``policy`` controller's torch is loaded only when it is asked for.
"""

from __future__ import annotations

import dataclasses
import importlib
import types
import typing
from typing import Any, Mapping, Sequence

from v2i2v.config import ConfigError, from_dict, to_dict
from v2i2v.controllers.base import Command, ControlContext, Controller

CONTROLLERS: dict[str, str] = {
    "rule": "v2i2v.controllers.rule:RuleController",
    "rsu-fcfs": "v2i2v.controllers.fcfs:FCFSController",
    "autoware": "v2i2v.controllers.autoware:AutowareController",
    "coop-perception": "v2i2v.controllers.autoware:CoopPerceptionController",
    "policy": "v2i2v.controllers.policy:PolicyController",
}
"""Controller name -> "module:class" of its :class:`Controller`."""


def controller_class(name: str) -> type[Controller]:
    """The controller class registered as ``name``; ValueError naming the known ones otherwise."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (controllers: {', '.join(CONTROLLERS)})")
    module, _, cls = CONTROLLERS[name].partition(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except ImportError as exc:
        raise ValueError(f"controller {name!r} cannot be loaded: {exc}") from None


def controller_config(name: str, config: Any = None) -> Any:
    """The typed config of controller ``name``: ``config`` itself if it is one, the defaults for
    None, else built from a mapping with unknown keys and bad values a ConfigError naming them."""
    cls = controller_class(name)
    ctype = cls.config_type
    if ctype is None:
        if config:
            raise ConfigError(f"controller {name!r} takes no options, got {', '.join(map(str, config))}")
        return None
    if config is None:
        return ctype()
    if isinstance(config, ctype):
        return config
    if not isinstance(config, Mapping):
        raise ConfigError(f"controller {name!r}: expected a {ctype.__name__} or a mapping, got {type(config).__name__}")
    return from_dict(ctype, dict(config), source=f"controller {name!r} options")


def make_controller(name: str, config: Any = None) -> Controller:
    """A fresh controller ``name`` built from ``config`` (see :func:`controller_config`)."""
    cls = controller_class(name)
    typed = controller_config(name, config)
    return cls() if cls.config_type is None else cls(typed)


def controller_config_dict(name: str, config: Any = None) -> dict[str, Any]:
    """The resolved config of controller ``name`` as plain data (for config.yaml)."""
    typed = controller_config(name, config)
    return to_dict(typed) if typed is not None else {}


def parse_controller_options(name: str, options: Sequence[str]) -> dict[str, Any]:
    """``key=value`` strings (``--controller-option``) as the nested mapping of controller
    ``name``'s config, each value converted to its field's type; a ConfigError names the
    option for an unknown key or a bad value."""
    ctype = controller_class(name).config_type
    out: dict[str, Any] = {}
    for text in options:
        key, eq, raw = text.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ConfigError(f"--controller-option {text!r}: expected key=value")
        if ctype is None:
            raise ConfigError(f"--controller-option {text!r}: controller {name!r} takes no options")
        parts = key.split(".")
        tp: Any = ctype
        target = out
        for depth, part in enumerate(parts):
            fields = {f.name: f for f in dataclasses.fields(tp)} if dataclasses.is_dataclass(tp) else {}
            if part not in fields:
                where = ".".join(parts[:depth]) or name
                known = ", ".join(sorted(fields)) or "none"
                raise ConfigError(f"--controller-option {text!r}: {where} has no option {part!r} (options: {known})")
            tp = typing.get_type_hints(tp)[part]
            if depth < len(parts) - 1:
                target = target.setdefault(part, {})
        try:
            target[parts[-1]] = _parse_value(tp, raw.strip())
        except ValueError as exc:
            raise ConfigError(f"--controller-option {text!r}: {exc}") from None
    controller_config(name, out)  # every value checked by the config itself (ranges, ...)
    return out


def _parse_value(tp: Any, raw: str) -> Any:
    """``raw`` as a value of type ``tp`` (float, int, bool, str, Optional of those, Literal)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if raw.lower() in ("none", "null") and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _parse_value(arg, raw)
            except ValueError:
                continue
        raise ValueError(f"{raw!r} is not a {' or '.join(getattr(a, '__name__', str(a)) for a in args)}")
    if origin is typing.Literal:
        if raw not in args:
            raise ValueError(f"{raw!r} is not one of {', '.join(map(repr, args))}")
        return raw
    if tp is bool:
        if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
            raise ValueError(f"expected true or false, got {raw!r}")
        return raw.lower() in ("true", "1", "yes")
    if tp is int:
        try:
            return int(raw)
        except ValueError:
            raise ValueError(f"expected an integer, got {raw!r}") from None
    if tp is float:
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"expected a number, got {raw!r}") from None
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"expected a finite number, got {raw!r}")
        return value
    if tp is str or tp is Any:
        return raw
    if dataclasses.is_dataclass(tp):
        raise ValueError("names a group of options: give one of its fields (key.field=value)")
    raise ValueError(f"options of type {tp} cannot be set from the command line")


__all__ = ["CONTROLLERS", "Command", "ControlContext", "Controller", "controller_class", "controller_config",
           "controller_config_dict", "make_controller", "parse_controller_options"]
