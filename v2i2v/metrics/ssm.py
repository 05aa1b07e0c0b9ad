"""Our conflicts against SUMO's own SSM device (``device.ssm``) on the same run.

Run with ``--sumo-option "--device.ssm.probability 1 --device.ssm.measures TTC
--device.ssm.thresholds 1.5 --device.ssm.range 50 --device.ssm.file X.xml"``
(the thresholds and range as :class:`~v2i2v.metrics.passage.MetricsConfig`'s
``ttc_conflict_s`` and ``range_m``), then::

    python -m v2i2v.metrics.ssm RUN_FOLDER X.xml

What is compared: unordered vehicle pairs with a CAV whose passage is in the
run's passages, over the whole trip (SSM has no RSU scope). Ours: the conflict
events (any scope) with a vehicle (not a pedestrian: SSM sees vehicles only).
SSM's: the conflicts whose minTTC is below the threshold.

Left out of both sides by design, and counted apart:

- pairs with a cyclist. Under the sublane model a cyclist rides at the edge
  of a lane and a car passes it within the same lane; SSM places every
  vehicle on its lane's centre line (it has no lateral position), so it
  takes the car for the cyclist's follower (or leader) on one line, and
  reports a following TTC (or, once they are side by side, its type-111
  "collision") for a pair that SUMO drives past each other without contact.
  Ours projects the footprints where SUMO draws them, side by side, so the
  two measures differ by construction; we keep ours (the road users' real
  lateral positions) and the comparison is of car pairs;
- minTTC records of encounter type 111 (SSM's "collision", the two
  footprints overlapping now) where SUMO reported no collision of the pair,
  for the same reason (two vehicles side by side in one lane).

SSM's output holds every encounter whose minTTC is below *its* threshold
(``--device.ssm.thresholds``); run it with a higher one (say 3.0) and the
pairs between the conflict threshold and it show too: :attr:`SsmAgreement.banded`
then counts our pair as matched when SSM's minTTC for it is within ``band_s``
of the threshold (a resolution effect at the threshold, not a disagreement).
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from v2i2v.sim.demand import BIKE_TYPE

SSM_COLLISION_TYPE = "111"  # SSM's encounter type for footprints that overlap (ENCOUNTER_TYPE_COLLISION)


@dataclass(frozen=True)
class SsmConflict:
    """One ``<conflict>`` of an SSM output file with a minTTC."""

    ego: str  # the vehicle carrying the device
    foe: str  # the other vehicle
    begin_s: float  # encounter begin [s]
    ttc_s: float  # minTTC value [s]
    ttc_time_s: float  # when it was reached [s]
    ttc_type: str  # SSM's encounter type code at minTTC ("2" following, "9" crossing, "111" collision, ...)


@dataclass(frozen=True)
class SsmAgreement:
    """Pairs in conflict by our measure and by SSM's, and how well they agree."""

    ours: frozenset[frozenset[str]]  # our conflict pairs (by-design exclusions left out)
    ssm: frozenset[frozenset[str]]  # SSM's conflict pairs (by-design exclusions left out)
    excluded: frozenset[frozenset[str]]  # pairs left out on both sides by design (cyclist pairs, SSM type 111)
    types: dict[frozenset[str], str] | None = None  # our conflict type of each of our pairs (its first event's)
    ssm_min_ttc: dict[frozenset[str], float] | None = None  # SSM's smallest minTTC of every pair it logged [s]
    ttc_conflict_s: float = 1.5  # the conflict threshold [s]

    @property
    def matched(self) -> frozenset[frozenset[str]]:
        return self.ours & self.ssm

    @property
    def precision(self) -> float:
        """Share of our pairs that SSM finds too (1 when we have none)."""
        return len(self.matched) / len(self.ours) if self.ours else 1.0

    def precision_of(self, *types: str) -> float:
        """:attr:`precision` over our pairs of the given conflict types only (1 when we have none)."""
        mine = {p for p in self.ours if (self.types or {}).get(p) in types}
        return len(mine & self.ssm) / len(mine) if mine else 1.0

    @property
    def recall(self) -> float:
        """Share of SSM's pairs that we find too (1 when SSM has none)."""
        return len(self.matched) / len(self.ssm) if self.ssm else 1.0

    def banded_precision(self, band_s: float) -> float:
        """:attr:`precision`, counting our pair as found by SSM too when SSM's minTTC for it is below
        the threshold plus ``band_s`` (needs SSM run with a threshold at least that high)."""
        near = {p for p in self.ours - self.ssm
                if (self.ssm_min_ttc or {}).get(p, float("inf")) < self.ttc_conflict_s + band_s}
        return (len(self.matched) + len(near)) / len(self.ours) if self.ours else 1.0

    def describe(self) -> str:
        """One line per figure, then the pairs only one side has (with SSM's minTTC where it logged one)."""
        lines = [f"ours {len(self.ours)}, ssm {len(self.ssm)}, both {len(self.matched)}, "
                 f"precision {self.precision:.3f}, recall {self.recall:.3f}, "
                 f"left out by design {len(self.excluded)}"]
        ssm_min = self.ssm_min_ttc or {}
        lines += [f"  only ours: {' '.join(sorted(p))} ({(self.types or {}).get(p, '')}; "
                  f"ssm minTTC {ssm_min.get(p, float('nan')):.2f})"
                  for p in sorted(self.ours - self.ssm, key=sorted)]
        lines += [f"  only ssm:  {' '.join(sorted(p))} (minTTC {ssm_min.get(p, float('nan')):.2f})"
                  for p in sorted(self.ssm - self.ours, key=sorted)]
        return "\n".join(lines)


def parse_ssm(path: str | Path) -> list[SsmConflict]:
    """The conflicts of an SSM output file that have a minTTC."""
    out = []
    for c in ET.parse(path).getroot().iter("conflict"):
        m = c.find("minTTC")
        if m is None or m.get("value") in (None, "NA"):
            continue
        out.append(SsmConflict(ego=c.get("ego"), foe=c.get("foe"), begin_s=float(c.get("begin")),
                               ttc_s=float(m.get("value")), ttc_time_s=float(m.get("time")),
                               ttc_type=str(m.get("type"))))
    return out


def compare_with_ssm(ssm: list[SsmConflict], events: pd.DataFrame, passages: pd.DataFrame,
                     ttc_conflict_s: float = 1.5) -> SsmAgreement:
    """Agreement of a run's conflict events (events.parquet) with SSM's conflicts (see the module docstring)."""
    cavs = set(passages["vehicle_id"])
    ev = events[events["kind"] == "conflict"]
    types = ev["conflict_type"] if "conflict_type" in ev else pd.Series([""] * len(ev), index=ev.index)
    kinds: dict[frozenset[str], str] = {}
    cyclists = {v for v in set(ev["vehicle_id"]) | set(ev["other_id"])
                if isinstance(v, str) and v.startswith(f"{BIKE_TYPE}.")}
    for a, b, t in zip(ev["vehicle_id"], ev["other_id"], types):
        if t == "cyclist":  # the foe of a cyclist conflict (a CAV is never a cyclist)
            cyclists.add(b if a in cavs else a)
        if t != "pedestrian" and (a in cavs or b in cavs):
            kinds.setdefault(frozenset((a, b)), t)
    col = events[events["kind"] == "collision"]
    collided = {frozenset((a, b)) for a, b in zip(col["vehicle_id"], col["other_id"])}
    theirs, excluded, ssm_min = set(), set(), {}
    for c in ssm:
        pair = frozenset((c.ego, c.foe))
        ssm_min[pair] = min(ssm_min.get(pair, float("inf")), c.ttc_s)
        if not pair & cavs:
            continue
        if not c.ttc_s < ttc_conflict_s:
            continue
        if pair & cyclists or any(v.startswith(f"{BIKE_TYPE}.") for v in pair):
            excluded.add(pair)
        else:
            if c.ttc_type == SSM_COLLISION_TYPE and pair not in collided:
                excluded.add(pair)
            else:
                theirs.add(pair)
    # a pair SSM logs as a type-111 overlap in one encounter and a real one in another counts as real;
    # a cyclist pair, or one SSM can only judge by its centre-line overlap, is left out on both sides
    excluded = {p for p in excluded if p not in theirs} | {p for p in kinds if p & cyclists}
    theirs -= excluded
    return SsmAgreement(ours=frozenset(set(kinds) - excluded), ssm=frozenset(theirs), excluded=frozenset(excluded),
                        types=kinds, ssm_min_ttc=ssm_min, ttc_conflict_s=ttc_conflict_s)


def compare_run(run_folder: str | Path, ssm_file: str | Path, ttc_conflict_s: float = 1.5) -> SsmAgreement:
    """:func:`compare_with_ssm` of a run folder (passages.parquet, events.parquet) and its SSM file."""
    run = Path(run_folder)
    return compare_with_ssm(parse_ssm(ssm_file), pd.read_parquet(run / "events.parquet"),
                            pd.read_parquet(run / "passages.parquet"), ttc_conflict_s)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Our conflict pairs against SUMO's SSM device on one run.")
    parser.add_argument("run", type=Path, help="run folder (passages.parquet, events.parquet)")
    parser.add_argument("ssm_file", type=Path, help="the run's --device.ssm.file output")
    parser.add_argument("--ttc", type=float, default=1.5, help="TTC conflict threshold [s]")
    args = parser.parse_args(argv)
    print(compare_run(args.run, args.ssm_file, args.ttc).describe())


if __name__ == "__main__":
    main()
