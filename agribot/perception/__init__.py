"""Perception: geometry (seed 000 Eq 12-14), person tracks and the Kalman target point."""
