"""Policy checkpoints: the weights with everything needed to refuse a wrong use of them.

A checkpoint (``torch.save`` of a plain dict, loaded with ``weights_only=True``) holds:
``format``, ``algorithm`` (``cql_bc``, later ``mappo``), ``config`` (the algorithm's config as a
dict), ``net`` (the encoder's sizes, :class:`~v2i2v.learn.nets.NetConfig`), ``features`` (the
token layout: name and scale of each column), ``observation`` (the
:class:`~v2i2v.codec.observation.ObservationConfig` the tokens were built with), ``accel_mapping``,
``data_fingerprint``, ``seed``, ``git_commit`` and ``state`` (network name -> state dict).

:func:`load_checkpoint` refuses a file that is missing, not a checkpoint, built on another
feature layout than the current code's, or whose weights do not fit the sizes it declares,
with a :class:`CheckpointError` that names the path and the mismatch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from v2i2v.codec import CodecConfig
from v2i2v.codec.observation import FEATURES, ObservationConfig
from v2i2v.learn.nets import GaussianActor, NetConfig

FORMAT = "v2i2v-policy/1"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and the mismatch."""


def feature_layout() -> list[list[Any]]:
    """The current token layout as [name, scale] pairs, in column order."""
    return [[f.name, float(f.scale)] for f in FEATURES]


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint (see the module doc for the fields)."""

    path: Path
    algorithm: str
    config: dict[str, Any]
    net: NetConfig
    observation: ObservationConfig
    accel_mapping: str
    data_fingerprint: str | None
    seed: int
    git_commit: str
    state: dict[str, dict[str, torch.Tensor]]
    extra: dict[str, Any]

    @property
    def single_cav(self) -> bool:
        """Whether the policy was trained on observations with one controlled CAV, in row 0 (offline
        CQL + BC: each transition replays one recorded vehicle as the CAV)."""
        return bool(self.extra.get("single_cav", self.algorithm == "cql_bc"))

    @property
    def codec(self) -> CodecConfig:
        """The observation/action codec the policy was trained with."""
        return CodecConfig(observation=self.observation, accel_mapping=self.accel_mapping)  # type: ignore[arg-type]

    def actor(self) -> GaussianActor:
        """The actor with its weights, in eval mode."""
        actor = GaussianActor(self.net)
        _load_state(actor, self.state["actor"], self.path, "actor")
        return actor.eval()


def save_checkpoint(path: Path, *, algorithm: str, config: Any, net: NetConfig, modules: dict[str, torch.nn.Module],
                    observation: ObservationConfig, accel_mapping: str, data_fingerprint: str | None, seed: int,
                    extra: dict[str, Any] | None = None) -> Path:
    """Write a checkpoint to ``path`` (its folder is made); ``extra``: plain data kept beside (e.g. curves)."""
    from v2i2v.io.results import git_commit

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {
        "format": FORMAT, "algorithm": algorithm,
        "config": dataclasses.asdict(config) if dataclasses.is_dataclass(config) else dict(config),
        "net": dataclasses.asdict(net), "features": feature_layout(),
        "observation": dataclasses.asdict(observation), "accel_mapping": accel_mapping,
        "data_fingerprint": data_fingerprint, "seed": int(seed), "git_commit": git_commit(),
        "state": {name: m.state_dict() for name, m in modules.items()}, "extra": extra or {},
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)
    return path


def load_checkpoint(path: Path, data_fingerprint: str | None = None) -> Checkpoint:
    """Read and check a checkpoint; with ``data_fingerprint``, also refuse one trained on other data."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint not found")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises pickle, zip and runtime errors alike for a foreign file
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a v2i2v policy checkpoint (format {FORMAT} expected)")
    check_features(blob["features"], path)
    net = NetConfig(**blob["net"])
    if net.n_features != len(FEATURES):
        raise CheckpointError(f"{path}: the networks take {net.n_features} features per token, "
                              f"the observation has {len(FEATURES)}")
    if data_fingerprint is not None and blob["data_fingerprint"] != data_fingerprint:
        raise CheckpointError(f"{path}: trained on data {str(blob['data_fingerprint'])[:12]}, "
                              f"not on {data_fingerprint[:12]}")
    ckpt = Checkpoint(path=path, algorithm=blob["algorithm"], config=blob["config"], net=net,
                      observation=ObservationConfig(**blob["observation"]), accel_mapping=blob["accel_mapping"],
                      data_fingerprint=blob["data_fingerprint"], seed=blob["seed"], git_commit=blob["git_commit"],
                      state=blob["state"], extra=blob.get("extra", {}))
    if net.max_entities != ckpt.observation.max_entities:
        raise CheckpointError(f"{path}: the position encoding holds {net.max_entities} tokens, "
                              f"the observation config {ckpt.observation.max_entities}")
    ckpt.actor()  # the weights must fit the declared sizes
    return ckpt


def check_features(features: list[list[Any]], path: Path | str) -> None:
    """CheckpointError naming the first column where ``features`` ([name, scale] pairs) differ from the code's."""
    current = feature_layout()
    for i, (theirs, ours) in enumerate(zip(features, current)):
        if theirs[0] != ours[0]:
            raise CheckpointError(f"{path}: feature layout differs at column {i}: {theirs[0]!r} in the checkpoint, "
                                  f"{ours[0]!r} in the observation")
        if abs(float(theirs[1]) - ours[1]) > 1e-9 * max(1.0, abs(ours[1])):
            raise CheckpointError(f"{path}: feature {ours[0]!r} is scaled by {theirs[1]:g} in the checkpoint, "
                                  f"by {ours[1]:g} in the observation")
    if len(features) != len(current):
        raise CheckpointError(f"{path}: {len(features)} features per token in the checkpoint, "
                              f"{len(current)} in the observation")


def _load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], path: Path, name: str) -> None:
    """load_state_dict with an error naming the first parameter whose shape or presence differs."""
    own = module.state_dict()
    for key, value in own.items():
        if key not in state:
            raise CheckpointError(f"{path}: {name} weights lack {key} (another network layout)")
        if tuple(state[key].shape) != tuple(value.shape):
            raise CheckpointError(f"{path}: {name}.{key} has shape {tuple(state[key].shape)} in the checkpoint, "
                                  f"{tuple(value.shape)} expected from its sizes")
    extra = sorted(set(state) - set(own))
    if extra:
        raise CheckpointError(f"{path}: {name} weights hold {extra[0]}, unknown to this network layout")
    module.load_state_dict(state)


def load_module(module: torch.nn.Module, ckpt: Checkpoint, name: str) -> torch.nn.Module:
    """Load network ``name`` of ``ckpt`` into ``module`` (shape mismatches are CheckpointErrors)."""
    if name not in ckpt.state:
        raise CheckpointError(f"{ckpt.path}: no {name} network (has {', '.join(ckpt.state)})")
    _load_state(module, ckpt.state[name], ckpt.path, name)
    return module
