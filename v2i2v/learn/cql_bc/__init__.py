"""Offline pre-training: CQL with twin critics plus behaviour cloning (paper Algorithm 1).

``config`` (the typed config, no torch), ``torch_impl`` (networks, losses, one update) and
``trainer`` (the loop, curves, the checkpoint)."""
