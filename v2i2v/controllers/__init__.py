"""Controllers: who drives the CAVs inside the RSU's service zone."""

from __future__ import annotations

from typing import Callable

from v2i2v.controllers.base import Command, ControlContext, Controller


def _rule() -> Controller:
    from v2i2v.controllers.rule import RuleController

    return RuleController()


def _fcfs() -> Controller:
    from v2i2v.controllers.fcfs import FCFSController

    return FCFSController()


def _autoware() -> Controller:
    from v2i2v.controllers.autoware import AutowareController

    return AutowareController()


def _coop() -> Controller:
    from v2i2v.controllers.autoware import CoopPerceptionController

    return CoopPerceptionController()


CONTROLLERS: dict[str, Callable[[], Controller]] = {
    "rule": _rule,
    "rsu-fcfs": _fcfs,
    "autoware": _autoware,
    "coop-perception": _coop,
}
"""Controller name -> factory."""


def make_controller(name: str) -> Controller:
    """A fresh controller by name; ValueError naming the known ones otherwise."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (controllers: {', '.join(CONTROLLERS)})")
    return CONTROLLERS[name]()


__all__ = ["CONTROLLERS", "Command", "ControlContext", "Controller", "make_controller"]
