"""The policy shipped with the testbed: ``--controller policy`` runs it when no checkpoint is named.

The checkpoint is package data (``v2i2v/policies/default.pt``, with its model card
``default.md`` beside it), trained with the project's own ``v2i2v train`` commands.
:func:`default_policy` gives its path, or an error saying how to make one where it is missing
(a checkout before the policy was checked in).
"""

from __future__ import annotations

from pathlib import Path

DEFAULT_POLICY: Path = Path(__file__).resolve().parent / "default.pt"
"""Where the shipped checkpoint lies (tests point it at a checkpoint of their own)."""


class MissingPolicyError(ValueError):
    """The shipped checkpoint is not there (a ValueError: the CLI reports it as bad input)."""


def default_policy() -> Path:
    """The shipped checkpoint's path; MissingPolicyError naming the path and how to train one."""
    path = DEFAULT_POLICY
    if not path.is_file():
        raise MissingPolicyError(
            f"the shipped policy {path} is missing: name a checkpoint (--policy PATH, or "
            f"--controller-option checkpoint=PATH), or train one (v2i2v train offline ..., then "
            f"v2i2v train online --init checkpoints/offline.pt --out checkpoints/online.pt) and copy it to {path}")
    return path


__all__ = ["DEFAULT_POLICY", "MissingPolicyError", "default_policy"]
