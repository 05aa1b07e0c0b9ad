"""Trajectory data for offline pre-training: the inD format, recordings of SUMO drives, and
transitions replayed through the shared observation codec."""
