"""The paper's latency: the age of the state every applied command was computed from, measured at
the CAV on short real runs, equals the configured delay plus uplink delay plus perception latency."""

from __future__ import annotations

import pytest

from v2i2v.channel.v2i import ChannelConfig
from v2i2v.perception import rsu_lidar
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.twin.local import PerceptionConfig


def _config(delay, uplink=0.0, perception=0.0, step=0.05, hold=None, **kw):
    return RunConfig(site="tokushima", controller="rsu-fcfs", passages=10**6, seed=0, step_length_s=step,
                     downlink=ChannelConfig(delay_s=delay, hold_s=hold), uplink=ChannelConfig(delay_s=uplink),
                     perception=PerceptionConfig(rsu=rsu_lidar(latency_s=perception)), **kw)


def _ages(config, commands=60, seconds=60.0):
    """Ages of the first ``commands`` applied commands [s] (or those of the first ``seconds``), and
    the run's fallback count then."""
    cosim = CoSimulation(config)
    cosim.start()
    try:
        for _ in range(int(round(seconds / config.step_length_s))):
            cosim.step()
            if len(cosim.actuation.ages) >= commands:
                break
    finally:
        cosim.close()
    return cosim.actuation.ages, sum(e["kind"] == "fallback" for e in cosim.events)


@pytest.mark.parametrize("delay, uplink, perception", [
    (0.05, 0.0, 0.0), (0.1, 0.0, 0.0), (0.2, 0.0, 0.0),
    (0.05, 0.05, 0.0), (0.1, 0.0, 0.05), (0.2, 0.05, 0.1),
])
def test_command_age_is_the_configured_total(delay, uplink, perception):
    config = _config(delay, uplink, perception)
    ages, fallbacks = _ages(config)
    assert len(ages) >= 60
    assert config.command_age_s == pytest.approx(delay + uplink + perception)
    assert min(ages) == pytest.approx(config.command_age_s, abs=1e-6)
    assert max(ages) == pytest.approx(config.command_age_s, abs=1e-6)
    assert fallbacks == 0  # the default hold scales with the delay


def test_a_fine_step_serves_a_latency_study():
    """At 0.01 s steps the delay, uplink delay and perception latency can be set to 10 ms."""
    config = _config(0.05, uplink=0.01, perception=0.02, step=0.01)
    ages, fallbacks = _ages(config)
    assert len(ages) >= 60 and fallbacks == 0
    assert min(ages) == pytest.approx(0.08, abs=1e-6) and max(ages) == pytest.approx(0.08, abs=1e-6)


def test_summary_reports_the_command_age():
    result = CoSimulation(RunConfig(site="tokushima", controller="rsu-fcfs", passages=1, seed=0,
                                    downlink=ChannelConfig(delay_s=0.1), uplink=ChannelConfig(delay_s=0.05))).run()
    s = result.summary
    assert s["commands_applied"] > 0
    assert s["command_age_configured_s"] == pytest.approx(0.15)
    assert s["command_age_p50_s"] == pytest.approx(0.15, abs=1e-6)
    assert s["command_age_p99_s"] == pytest.approx(0.15, abs=1e-6)
    assert s["warnings"] == []


@pytest.mark.parametrize("field, value, message", [
    ("uplink", ChannelConfig(delay_s=0.03), "uplink delay of 0.03 s is not a whole multiple"),
    ("perception", PerceptionConfig(rsu=rsu_lidar(latency_s=0.0288)), "perception latency of 0.0288 s"),
    ("perception", PerceptionConfig(interval_s=0.075), "perception interval of 0.075 s"),
])
def test_a_latency_the_step_cannot_represent_is_an_error(field, value, message):
    with pytest.raises(ValueError, match=message):
        CoSimulation(RunConfig(site="tokushima", **{field: value}))


def test_a_delay_that_reaches_the_hold_warns_and_the_default_hold_scales():
    stalled = _config(0.3, hold=0.3)
    (line,) = stalled.warnings()
    assert "reaches the 0.3 s hold" in line
    between = _config(0.25, hold=0.3)
    assert "fall back (brake) between commands" in between.warnings()[0]
    scaled = _config(0.3)
    assert scaled.warnings() == [] and scaled.command_hold_s == pytest.approx(0.45)
    assert _config(0.05).command_hold_s == pytest.approx(0.3)
    ages, fallbacks = _ages(stalled)
    assert fallbacks > 0  # what the warning says
    ages, fallbacks = _ages(scaled)
    assert len(ages) >= 60 and fallbacks == 0
