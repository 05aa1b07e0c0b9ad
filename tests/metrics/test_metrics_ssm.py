"""Our conflicts against SUMO's SSM device on short real runs, and the pedestrian-yielding measure.

What agrees and what cannot, by design (see v2i2v.metrics.ssm):

- SSM's encounter type 111 ("collision": both vehicles on the lane's centre
  line overlap) with no collision reported by SUMO: under the sublane model a
  cyclist rides beside a car in the same lane; our footprints are where SUMO
  draws them, side by side. Such pairs are left out on both sides.
- Crossing and merging TTC are defined differently in SSM (from the distance
  to the conflict entry, and only if the leader's estimated exit is later than
  the follower's entry, see test_metrics_sumo.py), and SSM gives no TTC for
  vehicles on adjacent lanes (a lane change before it is complete); ours
  projects both footprints along the paths. A pair near the 1.5 s threshold
  can fall on either side of it in one and not the other, so the precision
  held here is that of rear-end pairs (one path, the same definition); every
  SSM conflict must be among ours (recall), whatever its type.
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
    assert agreement.precision_of("rear_end") >= 0.9, agreement.describe()


def test_pedestrian_yield_is_measured_when_slowing(tmp_path):
    """campus crossing: cav1 (route n_s) meets ped1 on the north crosswalk and stops for it; its lowest
    speed while ped1 is on (or about to enter) the crosswalk, and the distance to the crosswalk then, are logged."""
    result = CoSimulation(RunConfig(site="campus", controller="rule", scenario="crossing", passages=2, seed=0)).run()
    cav1 = next(p for p in result.passages if p["route"] == "n_s")
    assert math.isfinite(cav1["ped_yield_speed_mps"]) and math.isfinite(cav1["ped_yield_distance_m"])
    assert 0.0 <= cav1["ped_yield_distance_m"] <= 30.0
    assert cav1["stop_time_s"] > 0 and cav1["ped_yield_speed_mps"] < 0.1  # it stopped: the lowest speed is the stop
