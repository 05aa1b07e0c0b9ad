"""Our conflicts against SUMO's SSM device on short real runs, and the pedestrian-yielding measure.

What is compared, and what is left out by design (see v2i2v.metrics.ssm):

- every vehicle-vehicle conflict pair with a CAV, whatever its type (rear-end,
  merging, crossing): precision and recall both ways;
- left out on both sides: pairs with a cyclist (under the sublane model a
  cyclist rides at the lane's edge and a car passes it in the same lane; SSM
  puts both on the lane's centre line and reports a following TTC, or its
  type-111 "collision" once they are side by side; our footprints are where
  SUMO draws them, side by side), and SSM's type-111 records of two vehicles
  side by side in one lane that SUMO did not report as a collision.

The definitions are SSM's where they differ from a pure constant-speed
projection: a merging or crossing pair counts only if it is on a collision
course with the decelerations under way (``MetricsConfig.braking_gate``, SSM's
arrival-time estimate), and a vehicle with a lane change still to make is
projected along its own lane (SSM: vehicles on adjacent lanes are not in
conflict until one changes lane). Differences that remain by design, each traced
pair by pair on 200-passage tokushima and campus runs under autoware (every pair
only we log is one of them, or at SSM's threshold):

- SSM drops a leader once its front has entered a junction lane off its
  follower's route, while our footprints still see its rear on the follower's
  way (SSM: type 18, "passed"; the real gaps then closed to 2.2-2.7 m);
- SSM puts every vehicle on its lane's centre line: a car riding 0.6 m off it
  (passing a bike) is missed, where the real boxes came within 0.07 m;
- SSM places a crossing or merging conflict at one point of the centre lines,
  where the footprints may meet metres before it (2.9 m and 5.8 m away in the
  two pairs traced; the real gaps closed to 0.39 m and 0.69 m).
"""

import math

import pandas as pd
import pytest

from v2i2v.metrics.ssm import compare_with_ssm, parse_ssm
from v2i2v.sim.cosim import CoSimulation, RunConfig

SSM_RANGE_M = 50.0  # = MetricsConfig.range_m
PASSAGES = 20


def ssm_run(tmp_path, site, controller="rule", passages=PASSAGES, **kw):
    ssm_file = tmp_path / "ssm.xml"
    options = [f"--device.ssm.probability 1 --device.ssm.measures TTC --device.ssm.thresholds 1.5 "
               f"--device.ssm.range {SSM_RANGE_M:g} --device.ssm.file {ssm_file}"]
    result = CoSimulation(RunConfig(site=site, controller=controller, passages=passages, seed=0,
                                    sumo_options=options, **kw)).run()
    return result, ssm_file


@pytest.mark.parametrize("site", ["tokushima", "hyogo"])
def test_vehicle_conflicts_agree_with_ssm(tmp_path, site):
    result, ssm_file = ssm_run(tmp_path, site)
    agreement = compare_with_ssm(parse_ssm(ssm_file), pd.DataFrame(result.events), pd.DataFrame(result.passages))
    assert len(agreement.ssm) >= 2, agreement.describe()  # enough pairs for the figures to mean something
    assert agreement.recall >= 0.9, agreement.describe()
    assert agreement.precision >= 0.9, agreement.describe()  # all types: rear-end, merging, crossing


def test_pedestrian_yield_is_measured_when_slowing(tmp_path):
    """campus crossing: cav1 (route n_s) meets ped1 on the north crosswalk and stops for it; its lowest
    speed while ped1 is on (or about to enter) the crosswalk, and the distance to the crosswalk then, are logged."""
    result = CoSimulation(RunConfig(site="campus", controller="rule", scenario="crossing", passages=2, seed=0)).run()
    cav1 = next(p for p in result.passages if p["route"] == "n_s")
    assert math.isfinite(cav1["ped_yield_speed_mps"]) and math.isfinite(cav1["ped_yield_distance_m"])
    assert 0.0 <= cav1["ped_yield_distance_m"] <= 30.0
    assert cav1["stop_time_s"] > 0 and cav1["ped_yield_speed_mps"] < 0.1  # it stopped: the lowest speed is the stop
