"""``policy``: a trained policy drives the CAVs under RSU control (DESIGN.md, Learning).

At each decision the RSU encodes its view with the observation/action codec
(:class:`v2i2v.codec.Codec`: the run's own, ``ctx.codec``, when its config is the one the
checkpoint was trained with, else one built from the checkpoint's), runs ONE batched forward
pass of the checkpoint's actor for all controlled CAVs (in ``torch.inference_mode``, on
``threads`` CPU threads), takes each CAV's deterministic action ``tanh(mean)`` from its own
token row, and decodes it into a :class:`Command` with the same codec (:meth:`Codec.command`,
the env's mapping).

Latency, per decision, with :func:`time.perf_counter`:

- ``T_obs``: from the view to the token matrix (the observation codec);
- ``T_dec``: from the observation ready to the commands returned (the forward pass and the
  action mapping), the decision latency of the paper.

:meth:`PolicyController.stats` gives their p50/p99 (and the mean), which the run's
``summary.json`` carries. Torch is imported when a checkpoint is loaded, not with this module.

Without a checkpoint the controller runs the policy shipped with the testbed
(:func:`v2i2v.policies.default_policy`). With ``shield`` (``--shield``) every command passes the
safety shield (:mod:`v2i2v.controllers.shield`) before it is sent; its interventions go into
:meth:`PolicyController.stats` under ``shield``. It is off for the paper's comparison.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from v2i2v.controllers.base import Command, ControlContext, Controller
from v2i2v.controllers.shield import Shield, ShieldConfig
from v2i2v.policies import default_policy
from v2i2v.world import RoadUsers


@dataclass(frozen=True)
class PolicyConfig:
    """Settings of the ``policy`` controller."""

    checkpoint: str | None = None  # path of the checkpoint to run (``--policy PATH``); None: the shipped one
    threads: int = 1  # torch CPU threads of the forward pass [-]
    # one observation per controlled CAV with it as the only controlled one (row 0) and the other
    # CAVs as the vehicles its training data held, instead of one joint observation; None: what
    # the checkpoint was trained on (an offline CQL + BC one: single-CAV transitions) [-]
    per_cav: bool | None = None
    shield: bool = False  # check every command against the road users on the CAV's path (``--shield``)
    shield_params: ShieldConfig = field(default_factory=ShieldConfig)  # the shield's settings

    def __post_init__(self) -> None:
        if self.threads < 1:
            raise ValueError(f"threads must be at least 1, got {self.threads}")


class PolicyController(Controller):
    """Runs a checkpoint's actor for every CAV the RSU controls (see the module doc)."""

    name = "policy"
    config_type = PolicyConfig
    takes_over = True

    def __init__(self, config: PolicyConfig | None = None) -> None:
        self.config = config or PolicyConfig()
        self.checkpoint = None
        self.actor = None
        self.shield: Shield | None = None
        self.load(self.config.checkpoint if self.config.checkpoint is not None else default_policy())
        self.t_obs_s: list[float] = []
        self.t_dec_s: list[float] = []
        self.t_shield_s: list[float] = []

    def load(self, path: str) -> None:
        """Load the checkpoint at ``path`` (a CheckpointError names a missing file or a mismatch)."""
        from v2i2v.learn.checkpoint import load_checkpoint

        self.checkpoint = load_checkpoint(path)
        self.actor = self.checkpoint.actor()

    def reset(self, ctx: ControlContext) -> None:
        super().reset(ctx)
        import torch

        from v2i2v.codec import Codec

        torch.set_num_threads(self.config.threads)  # the RSU's decision runs on this many cores
        self._torch = torch
        wanted = self.checkpoint.codec
        self.codec = ctx.codec if ctx.codec is not None and ctx.codec.config == wanted else Codec(ctx.site, wanted)
        self.per_cav = self.config.per_cav if self.config.per_cav is not None else self.checkpoint.single_cav
        self.t_obs_s, self.t_dec_s, self.t_shield_s = [], [], []
        self.shield = Shield(ctx, self.config.shield_params) if self.config.shield else None

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        torch, codec = self._torch, self.codec
        t0 = time.perf_counter()
        if self.per_cav:
            # the data's scenes had one CAV (the ego, row 0) among human-driven vehicles
            as_trained = dataclasses.replace(view, is_cav=np.zeros(len(view), dtype=bool))
            rows = [codec.observe(as_trained, [vid], self.ctx.cav_routes, self.ctx.signals)
                    for vid in sorted(set(controlled) & set(view.ids))]
            rows = [o for o in rows if o.n_controlled]
            ids = [o.ids[0] for o in rows]
            tokens_np = np.stack([o.tokens for o in rows]) if rows else None  # (n, E, F)
            mask_np = np.stack([o.mask for o in rows]) if rows else None  # (n, E)
        else:
            obs = codec.observe_context(view, controlled, self.ctx)
            ids = list(obs.ids[:obs.n_controlled])
            tokens_np, mask_np = obs.tokens[None], obs.mask[None]  # (1, E, F), (1, E)
        t1 = time.perf_counter()
        actions = np.zeros((0, 2))
        if ids:
            with torch.inference_mode():
                out = self.actor(torch.from_numpy(tokens_np), torch.from_numpy(mask_np))  # (b, E, 2)
                actions = (out[:, 0] if self.per_cav else out[0, :len(ids)]).numpy()  # (n_controlled, 2)
        lanes = dict(zip(view.ids, view.lane)) if view.lane else {}
        commands = {vid: codec.command(actions[k], lanes.get(vid, "")) for k, vid in enumerate(ids)}
        t2 = time.perf_counter()
        self.t_obs_s.append(t1 - t0)
        self.t_dec_s.append(t2 - t1)
        if self.shield is not None:  # after T_dec: the paper's latency is the policy's own
            commands = self.shield.check(view, commands)
            self.t_shield_s.append(time.perf_counter() - t2)
        return commands

    def stats(self) -> dict[str, Any]:
        """Decision latency: p50, p99 and mean of T_dec and T_obs (and the shield's check time,
        T_shield) over the run's decisions [s]; the shield's interventions under ``shield``."""
        out: dict[str, Any] = {"decisions": len(self.t_dec_s)}
        timed = [("t_dec", self.t_dec_s), ("t_obs", self.t_obs_s)]
        if self.shield is not None:
            timed.append(("t_shield", self.t_shield_s))
        for name, values in timed:
            v = np.asarray(values)
            out.update({f"{name}_p50_s": float(np.percentile(v, 50)) if len(v) else None,
                        f"{name}_p99_s": float(np.percentile(v, 99)) if len(v) else None,
                        f"{name}_mean_s": float(v.mean()) if len(v) else None})
        if self.checkpoint is not None:
            out.update(checkpoint=str(self.checkpoint.path), threads=self.config.threads, per_cav=bool(self.per_cav))
        if self.shield is not None:
            out["shield"] = self.shield.stats()
        return out
