"""Run-level figures from the passage table."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from v2i2v.metrics.projection import CONFLICT_TYPES


def summarize(passages: pd.DataFrame) -> dict[str, Any]:
    """Conflict rate, collisions, travel time and DRAC statistics over a run's passages.

    ``conflict_rate`` is R_conf(n) = N_conf_total(n) / n over all n passages,
    N_conf_total the run's in-scope conflict events, each counted once (a
    CAV–CAV conflict shows in both passages' ``conflicts`` but in the per-type
    counts of one of them only, so it is the sum of the per-type counts);
    ``conflicts_by_type`` those events by type, and ``conflict_rate_by_type``
    per passage; ``conflict_rate_trip`` the whole-trip conflicts per passage,
    counted per passage (a CAV–CAV one twice). ``drac_mean`` is the mean of
    the passages' mean DRAC and ``drac_var`` its variance across passages
    (passages without a closing pair are left out). A table from before the
    per-type counts (no ``conflicts_<type>`` columns) falls back to the
    per-passage ``conflicts``.
    """
    n = int(len(passages))
    if n == 0:
        return {"passages": 0, "conflict_rate": None, "collisions": 0, "travel_time_mean_s": None,
                "travel_time_std_s": None, "drac_mean": None, "drac_var": None}
    tt = passages["travel_time_s"].to_numpy(dtype=float)
    drac = passages["drac_mean"].to_numpy(dtype=float)
    drac = drac[np.isfinite(drac)]
    conflicts = passages["conflicts"].to_numpy(dtype=float)
    typed = [f"conflicts_{t}" for t in CONFLICT_TYPES]
    out: dict[str, Any] = {"passages": n}
    if all(c in passages for c in typed):
        by_type = {t: int(passages[f"conflicts_{t}"].sum()) for t in CONFLICT_TYPES}
        out["conflict_rate"] = float(sum(by_type.values()) / n)
        out["conflicts_by_type"] = by_type
        out["conflict_rate_by_type"] = {t: c / n for t, c in by_type.items()}
    else:
        out["conflict_rate"] = float(conflicts.sum() / n)
    if "conflicts_trip" in passages:
        out["conflict_rate_trip"] = float(passages["conflicts_trip"].sum() / n)
    ped_yield = passages["ped_yield_distance_m"].to_numpy(dtype=float) if "ped_yield_distance_m" in passages else np.zeros(0)
    ped_yield = ped_yield[np.isfinite(ped_yield)]
    out.update({
        "passages_with_conflict": int((conflicts > 0).sum()),
        "collisions": int(passages["collisions"].sum()),
        "travel_time_mean_s": float(tt.mean()),
        "travel_time_std_s": float(tt.std(ddof=1)) if n > 1 else 0.0,
        "zone_time_mean_s": float(passages["zone_time_s"].mean()),
        "stop_time_mean_s": float(passages["stop_time_s"].mean()),
        "drac_mean": float(drac.mean()) if len(drac) else None,
        "drac_var": float(drac.var(ddof=1)) if len(drac) > 1 else None,
        "ped_yield_distance_mean_m": float(ped_yield.mean()) if len(ped_yield) else None,
        "fallbacks": int(passages["fallbacks"].sum()),
    })
    return out
