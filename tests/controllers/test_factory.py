"""Controllers built by name from typed configs; what they need declared on their classes;
signal states read from the controller's context."""

from __future__ import annotations

import pytest

from v2i2v.config import ConfigError
from v2i2v.controllers import (
    CONTROLLERS, controller_class, controller_config, make_controller, parse_controller_options,
)
from v2i2v.controllers.autoware import AutowareParams
from v2i2v.controllers.base import ControlContext, Controller
from v2i2v.controllers.fcfs import FCFSConfig
from v2i2v.sites.site import load_site


def test_every_registered_controller_declares_its_needs_on_its_class():
    for name in CONTROLLERS:
        try:
            cls = controller_class(name)
        except ValueError:  # a controller whose extras (torch) are not installed
            continue
        assert issubclass(cls, Controller) and cls.name == name
        for attr in ("takes_over", "onboard_everywhere", "with_rsu_detections"):
            assert isinstance(getattr(cls, attr), bool), (name, attr)
        assert cls.config_type is not None, name  # every controller is built from a typed config
    assert controller_class("rule").takes_over is False and not controller_class("rule").onboard_everywhere
    assert controller_class("autoware").onboard_everywhere and not controller_class("autoware").with_rsu_detections
    assert controller_class("coop-perception").with_rsu_detections
    assert controller_class("rsu-fcfs").takes_over and not controller_class("rsu-fcfs").onboard_everywhere


def test_make_controller_from_defaults_a_typed_config_or_a_mapping():
    assert make_controller("rsu-fcfs").config == FCFSConfig()
    typed = FCFSConfig(buffer_s=2.0)
    assert make_controller("rsu-fcfs", typed).config is typed
    built = make_controller("rsu-fcfs", {"buffer_s": 1.5, "planner": {"min_gap_m": 3.0}})
    assert built.config.buffer_s == 1.5 and built.planner_params.min_gap_m == 3.0
    assert make_controller("autoware", {"time_headway_s": 2.0}).planner_params == AutowareParams(time_headway_s=2.0)
    with pytest.raises(ConfigError, match="bufer_s: unknown key"):
        controller_config("rsu-fcfs", {"bufer_s": 1.0})
    with pytest.raises(ValueError, match="unknown controller 'nope'"):
        make_controller("nope")


def test_controller_options_are_typed_by_their_fields_and_errors_name_the_option():
    opts = parse_controller_options("rsu-fcfs", ["buffer_s=2", "max_iterations=7", "planner.min_gap_m=3.5"])
    assert opts == {"buffer_s": 2.0, "max_iterations": 7, "planner": {"min_gap_m": 3.5}}
    assert isinstance(opts["buffer_s"], float)
    assert make_controller("rsu-fcfs", opts).config.max_iterations == 7
    with pytest.raises(ConfigError, match=r"--controller-option 'nope=1': rsu-fcfs has no option 'nope'"):
        parse_controller_options("rsu-fcfs", ["nope=1"])
    with pytest.raises(ConfigError, match=r"'planner.gap=1': planner has no option 'gap'"):
        parse_controller_options("rsu-fcfs", ["planner.gap=1"])
    with pytest.raises(ConfigError, match=r"'buffer_s=fast': expected a number"):
        parse_controller_options("rsu-fcfs", ["buffer_s=fast"])
    with pytest.raises(ConfigError, match=r"'buffer_s=nan': expected a finite number"):
        parse_controller_options("rsu-fcfs", ["buffer_s=nan"])
    with pytest.raises(ConfigError, match=r"'max_iterations=2.5': expected an integer"):
        parse_controller_options("rsu-fcfs", ["max_iterations=2.5"])
    with pytest.raises(ConfigError, match="expected key=value"):
        parse_controller_options("autoware", ["min_gap_m"])
    with pytest.raises(ConfigError, match="rule has no option 'x'"):
        parse_controller_options("rule", ["x=1"])


def test_signal_state_comes_from_the_context_signals():
    site = load_site("fukuoka")
    ctx = ControlContext(site=site, step_length_s=0.05, signal_links={":J_0_0": ("J", 2)}, signals={"J": "rrGr"})
    assert ctx.signal_state(":J_0_0") == "G"
    ctx.signals = {"J": "rryr"}  # the co-simulation refreshes the states every step
    assert ctx.signal_state(":J_0_0") == "y"
    assert ctx.signal_state(":other_0") == "O"  # unsignalised
    assert ControlContext(site=site, step_length_s=0.05, signal_override=lambda lane: "r").signal_state("x") == "r"
    assert ctx.conflicts is ctx.conflicts  # the site's conflict map, built once
