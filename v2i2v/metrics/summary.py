"""Run-level figures from the passage table."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd


def summarize(passages: pd.DataFrame) -> dict[str, Any]:
    """Conflict rate, collisions, travel time and DRAC statistics over a run's passages.

    ``conflict_rate`` is R_conf(n) = N_conf_total(n) / n over all n passages;
    ``drac_mean`` is the mean of the passages' mean DRAC and ``drac_var`` its
    variance across passages (passages without a closing pair are left out).
    """
    n = int(len(passages))
    if n == 0:
        return {"passages": 0, "conflict_rate": None, "collisions": 0, "travel_time_mean_s": None,
                "travel_time_std_s": None, "drac_mean": None, "drac_var": None}
    tt = passages["travel_time_s"].to_numpy(dtype=float)
    drac = passages["drac_mean"].to_numpy(dtype=float)
    drac = drac[np.isfinite(drac)]
    conflicts = passages["conflicts"].to_numpy(dtype=float)
    return {
        "passages": n,
        "conflict_rate": float(conflicts.sum() / n),
        "passages_with_conflict": int((conflicts > 0).sum()),
        "collisions": int(passages["collisions"].sum()),
        "travel_time_mean_s": float(tt.mean()),
        "travel_time_std_s": float(tt.std(ddof=1)) if n > 1 else 0.0,
        "zone_time_mean_s": float(passages["zone_time_s"].mean()),
        "stop_time_mean_s": float(passages["stop_time_s"].mean()),
        "drac_mean": float(drac.mean()) if len(drac) else None,
        "drac_var": float(drac.var(ddof=1)) if len(drac) > 1 else None,
        "fallbacks": int(passages["fallbacks"].sum()),
    }
