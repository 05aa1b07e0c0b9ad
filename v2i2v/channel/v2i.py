"""The V2I link between the RSU and the CAVs.

A message carries its send time and is delivered ``delay`` later (plus
optional jitter), unless the loss model drops it. The delay must be a whole
number of simulation steps: a delay the clock cannot represent is an error,
not a silent rounding. Delivery happens at step boundaries, so a jittered
message arrives at the first step at or after its due time.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar

import numpy as np

from v2i2v.sim.simulation import steps_of

P = TypeVar("P")


@dataclass(frozen=True)
class ChannelConfig:
    """Link model for one direction of the V2I link."""

    delay_s: float = 0.05  # one-way delay between send and delivery [s]
    jitter_s: float = 0.0  # standard deviation of an extra, non-negative delay (half-normal) [s]
    loss: Literal["none", "bernoulli", "bursty"] = "none"  # loss model
    loss_prob: float = 0.0  # Bernoulli loss probability, or the long-run loss rate of the bursty model [0..1]
    burst_length: float = 5.0  # mean number of consecutive losses in the bursty model [messages]
    # a command computed from a state older than this is stale and the CAV falls back
    # (None: :func:`default_hold_s`, which scales with the delay) [s]
    hold_s: float | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # NaN passes every comparison below
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{f.name} must be a finite number, got {value}")
        if self.delay_s < 0:
            raise ValueError(f"delay_s must be >= 0, got {self.delay_s}")
        if self.jitter_s < 0:
            raise ValueError(f"jitter_s must be >= 0, got {self.jitter_s}")
        if not 0.0 <= self.loss_prob < 1.0:
            raise ValueError(f"loss_prob must be in [0, 1), got {self.loss_prob}")
        if self.burst_length < 1.0:
            raise ValueError(f"burst_length must be >= 1, got {self.burst_length}")
        if self.hold_s is not None and self.hold_s <= 0:
            raise ValueError(f"hold_s must be positive, got {self.hold_s}")

    def validate_for(self, step_length_s: float) -> None:
        """Raise ValueError if the delay is not a whole number of steps."""
        steps_of(self.delay_s, step_length_s, "V2I delay")


MIN_HOLD_S = 0.3
"""The shortest default command hold [s]: a few lost commands in a row do not stop a CAV."""


def default_hold_s(command_age_s: float, decision_interval_s: float, step_length_s: float) -> float:
    """The stale-command hold that never runs out between two commands on a lossless link:
    a command is first applied ``command_age_s`` after its state and the next one follows a
    decision interval later; at least :data:`MIN_HOLD_S` [s]."""
    return max(MIN_HOLD_S, command_age_s + decision_interval_s + step_length_s)


@dataclass(frozen=True)
class Message(Generic[P]):
    """A message on the link."""

    sent_s: float  # time it was sent [s]
    sender: str  # who sent it
    receiver: str  # whom it is for
    payload: P


class V2IChannel(Generic[P]):
    """A delayed, lossy, jittered message queue (one direction of the link)."""

    def __init__(self, config: ChannelConfig, step_length_s: float, rng: np.random.Generator) -> None:
        config.validate_for(step_length_s)
        self.config = config
        self.step_length_s = step_length_s
        self.rng = rng
        self._queue: list[tuple[float, int, Message[P]]] = []
        self._order = itertools.count()
        self._bad = False  # Gilbert-Elliott state of the bursty model
        self.sent = 0
        self.lost = 0

    def _lost(self) -> bool:
        cfg = self.config
        if cfg.loss == "none" or cfg.loss_prob == 0.0:
            return False
        if cfg.loss == "bernoulli":
            return bool(self.rng.random() < cfg.loss_prob)
        # Gilbert-Elliott with loss in the bad state only: leaving 'bad' with 1/burst_length
        # gives bursts of that mean length; entering it is set so the long-run rate is loss_prob.
        p_exit = 1.0 / cfg.burst_length
        p_enter = cfg.loss_prob * p_exit / (1.0 - cfg.loss_prob)
        self._bad = bool(self.rng.random() < (1.0 - p_exit if self._bad else p_enter))
        return self._bad

    def send(self, now_s: float, sender: str, receiver: str, payload: P) -> bool:
        """Queue a message sent now; False if the loss model dropped it."""
        self.sent += 1
        if self._lost():
            self.lost += 1
            return False
        due = now_s + self.config.delay_s
        if self.config.jitter_s > 0:
            due += abs(float(self.rng.normal(0.0, self.config.jitter_s)))
        heapq.heappush(self._queue, (due, next(self._order), Message(now_s, sender, receiver, payload)))
        return True

    def deliver(self, now_s: float) -> list[Message[P]]:
        """Messages due by ``now_s``, in the order they fall due."""
        out = []
        eps = 1e-6 * self.step_length_s
        while self._queue and self._queue[0][0] <= now_s + eps:
            out.append(heapq.heappop(self._queue)[2])
        return out

    def pending(self) -> int:
        return len(self._queue)

    def stats(self) -> dict[str, Any]:
        return {"sent": self.sent, "lost": self.lost, "pending": self.pending()}
