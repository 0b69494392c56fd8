"""Pose estimation on real images: backends behind one Protocol, selected by name."""
