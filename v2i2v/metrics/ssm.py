"""Our conflicts against SUMO's own SSM device (``device.ssm``) on the same run.

Run with ``--sumo-option "--device.ssm.probability 1 --device.ssm.measures TTC
--device.ssm.thresholds 1.5 --device.ssm.range 50 --device.ssm.file X.xml"``
(the thresholds and range as :class:`~v2i2v.metrics.passage.MetricsConfig`'s
``ttc_conflict_s`` and ``range_m``), then::

    python -m v2i2v.metrics.ssm RUN_FOLDER X.xml

What is compared: unordered vehicle pairs with a CAV whose passage is in the
run's passages, over the whole trip (SSM has no RSU scope). Ours: the conflict
events (any scope) with a vehicle (not a pedestrian: SSM sees vehicles only).
SSM's: the conflicts whose minTTC is below the threshold. Left out of SSM's
by design: minTTC records of encounter type 111 (SSM's "collision", the two
footprints overlapping now) where SUMO reported no collision of the pair:
under the sublane model a cyclist rides beside a car in the same lane, and SSM
places both on the lane's centre line (an overlap); our footprints are where
SUMO draws the vehicles, side by side, not touching. Such a pair is left out
of ours too: SSM cannot judge it.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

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

    ours: frozenset[frozenset[str]]  # our conflict pairs
    ssm: frozenset[frozenset[str]]  # SSM's conflict pairs (by-design exclusions left out)
    excluded: frozenset[frozenset[str]]  # pairs left out on both sides by design (SSM type 111 without a collision)
    types: dict[frozenset[str], str] | None = None  # our conflict type of each of our pairs (its first event's)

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

    def describe(self) -> str:
        """One line per figure, then the pairs only one side has."""
        lines = [f"ours {len(self.ours)}, ssm {len(self.ssm)}, both {len(self.matched)}, "
                 f"precision {self.precision:.3f}, recall {self.recall:.3f}, "
                 f"ssm type-111 pairs left out {len(self.excluded)}"]
        lines += [f"  only ours: {' '.join(sorted(p))} ({(self.types or {}).get(p, '')})"
                  for p in sorted(self.ours - self.ssm, key=sorted)]
        lines += [f"  only ssm:  {' '.join(sorted(p))}" for p in sorted(self.ssm - self.ours, key=sorted)]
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
    if "conflict_type" in ev:
        ev = ev[ev["conflict_type"] != "pedestrian"]
    types = ev["conflict_type"] if "conflict_type" in ev else pd.Series([""] * len(ev), index=ev.index)
    kinds: dict[frozenset[str], str] = {}
    for a, b, t in zip(ev["vehicle_id"], ev["other_id"], types):
        if a in cavs or b in cavs:
            kinds.setdefault(frozenset((a, b)), t)
    ours = set(kinds)
    col = events[events["kind"] == "collision"]
    collided = {frozenset((a, b)) for a, b in zip(col["vehicle_id"], col["other_id"])}
    theirs, excluded = set(), set()
    for c in ssm:
        pair = frozenset((c.ego, c.foe))
        if c.ttc_s >= ttc_conflict_s or not pair & cavs:
            continue
        if c.ttc_type == SSM_COLLISION_TYPE and pair not in collided:
            excluded.add(pair)
        else:
            theirs.add(pair)
    # a pair SSM logs as a type-111 overlap in one encounter and a real one in another counts as real;
    # a pair SSM can only judge by its centre-line overlap is left out on both sides
    excluded -= theirs
    return SsmAgreement(ours=frozenset(ours - excluded), ssm=frozenset(theirs), excluded=frozenset(excluded),
                        types=kinds)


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
