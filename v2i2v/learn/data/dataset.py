"""A data folder (``data/<site>``): its inD recordings and the transitions made from them.

``v2i2v record`` writes the recording(s) and ``transitions.npz`` into the folder; the trainer
calls :func:`transitions_for` with the folder, which returns the transitions file's content,
(re)building it first when it is missing or was made from other recordings, another site or
another replay config (its ``meta["source_key"]`` says which). The site and the mapping
(offset, mirror) come from the folder's ``mapping.json`` (``v2i2v transitions --site ... --mirror``
writes it, so later calls need no arguments), else the site from the recording's
``XX_v2i2v.json`` (written by ``v2i2v record``) and no offset or mirror.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable

import numpy as np

from v2i2v.config import from_dict, to_dict
from v2i2v.learn.data.ind import read_recording, recording_files, recording_prefixes
from v2i2v.learn.data.mapping import MapConfig, map_recording
from v2i2v.learn.data.replay import ReplayConfig, replay
from v2i2v.learn.data.transitions import Transitions
from v2i2v.sites.site import Site, load_site

TRANSITIONS_FILE = "transitions.npz"
MAPPING_FILE = "mapping.json"
FORMAT_VERSION = 1  # bump when the replay's output changes for the same inputs


def save_mapping(data_dir: Path, site: Site, mapping: MapConfig) -> Path:
    """Write the folder's ``mapping.json``: the site and mapping its recordings are replayed with."""
    path = Path(data_dir) / MAPPING_FILE
    path.write_text(json.dumps({"site": str(site.folder), "mapping": to_dict(mapping)}, indent=2) + "\n")
    return path


def mapping_of(data_dir: Path) -> MapConfig:
    """The mapping in the folder's ``mapping.json`` (none: no offset, no mirror)."""
    path = Path(data_dir) / MAPPING_FILE
    if not path.is_file():
        return MapConfig()
    return from_dict(MapConfig, json.loads(path.read_text()).get("mapping", {}), source=str(path))


def site_of(data_dir: Path) -> str:
    """The site of a data folder: its ``mapping.json``'s, else the one ``v2i2v record`` recorded on."""
    data_dir = Path(data_dir)
    if (data_dir / MAPPING_FILE).is_file():
        return json.loads((data_dir / MAPPING_FILE).read_text())["site"]
    for prefix in recording_prefixes(data_dir):
        info = data_dir / f"{prefix}_v2i2v.json"
        if info.is_file():
            meta = json.loads(info.read_text())
            folder = meta.get("site_folder")
            return folder if folder and Path(folder).is_dir() else meta["site"]
    raise ValueError(f"{data_dir}: no XX_v2i2v.json says which site the recordings are from: pass the site "
                     "whose net covers the recorded area (--site)")


def source_key(data_dir: Path, site: Site, mapping: MapConfig, config: ReplayConfig) -> str:
    """SHA-256 of everything the transitions depend on: the recordings' files, the site's net and
    site.yaml, the mapping and replay configs."""
    h = hashlib.sha256(f"v{FORMAT_VERSION}".encode())
    for prefix in recording_prefixes(data_dir):
        for path in recording_files(data_dir, prefix).values():
            h.update(path.name.encode())
            h.update(hashlib.sha256(path.read_bytes()).digest() if path.is_file() else b"-")
    for path in (site.net_file, site.folder / "site.yaml"):
        h.update(hashlib.sha256(Path(path).read_bytes()).digest())
    h.update(json.dumps([to_dict(mapping), to_dict(config)], sort_keys=True, default=str).encode())
    return h.hexdigest()


def build_transitions(data_dir: Path, site: Site, mapping: MapConfig = MapConfig(),
                      config: ReplayConfig = ReplayConfig(),
                      on_progress: Callable[[str, int, int], None] | None = None) -> Transitions:
    """The transitions of every recording in ``data_dir`` replayed on ``site``, concatenated;
    ``meta["recordings"]`` holds each one's source, row range and replay report."""
    data_dir = Path(data_dir)
    prefixes = recording_prefixes(data_dir)
    if not prefixes:
        raise ValueError(f"{data_dir}: no inD recording (no XX_tracks.csv); make one with v2i2v record")
    parts, reports, start = [], [], 0
    for prefix in prefixes:
        recording = map_recording(read_recording(data_dir, prefix), site, mapping)
        progress = (lambda done, total, p=prefix: on_progress(p, done, total)) if on_progress else None
        part, report = replay(recording, site, config, progress)
        parts.append(part)
        reports.append({"prefix": prefix, "source": recording.source, "rows": [start, start + len(part)],
                        **report.summary()})
        start += len(part)
    arrays = {name: np.concatenate([getattr(p, name) for p in parts]) for name in parts[0].arrays()}
    meta = {**parts[0].meta, "recordings": reports, "source": str(data_dir),
            "mapping": to_dict(mapping), "replay_config": to_dict(config)}
    meta.pop("replay", None)
    meta["replay"] = _pooled(reports)
    return Transitions(**arrays, meta=meta)


def _pooled(reports: list[dict]) -> dict:
    """Counts summed over recordings and errors weighted by their transitions."""
    out: dict = {}
    for key in ("egos", "transitions"):
        out[key] = {m: sum(r[key][m] for r in reports) for m in reports[0][key]}
    n = [max(sum(r["transitions"].values()), 1) for r in reports]
    for key in ("accel_rms_mps2", "accel_vs_column_rms_mps2", "lateral_speed_rms_mps", "position_rms_m"):
        out[key] = float(np.sqrt(sum(w * r[key] ** 2 for w, r in zip(n, reports)) / sum(n)))
    out["position_max_m"] = max(r["position_max_m"] for r in reports)
    out["clipped_share"] = float(sum(w * r["clipped_share"] for w, r in zip(n, reports)) / sum(n))
    out["labelled_rows_per_transition"] = float(sum(w * r["labelled_rows_per_transition"]
                                                    for w, r in zip(n, reports)) / sum(n))
    out["collisions"] = sum(r["collisions"] for r in reports)
    out["route_agreement"] = {k: sum(r["route_agreement"][k] for r in reports) for k in ("agree", "disagree")}
    return out


def transitions_for(data_dir: Path, site: str | Path | Site | None = None, mapping: MapConfig | None = None,
                    config: ReplayConfig = ReplayConfig(), rebuild: bool = False,
                    on_progress: Callable[[str, int, int], None] | None = None) -> Transitions:
    """The transitions of data folder ``data_dir``: ``transitions.npz`` there if it was made from
    these recordings with this site, mapping and config, else built now and saved there (see the
    module doc); ``site`` and ``mapping`` default to the folder's own."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise FileNotFoundError(f"{data_dir}: no such data folder (make one with v2i2v record --out {data_dir})")
    site = site if isinstance(site, Site) else load_site(site if site is not None else site_of(data_dir))
    mapping = mapping if mapping is not None else mapping_of(data_dir)
    key = source_key(data_dir, site, mapping, config)
    path = data_dir / TRANSITIONS_FILE
    if path.is_file() and not rebuild:
        try:
            cached = Transitions.load(path)
        except ValueError:
            cached = None
        if cached is not None and cached.meta.get("source_key") == key:
            return cached
    transitions = build_transitions(data_dir, site, mapping, config, on_progress)
    transitions = Transitions(**transitions.arrays(),
                              meta={**transitions.meta, "source_key": key})
    transitions.save(path)
    return Transitions.load(path)
