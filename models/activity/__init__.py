"""Harvest/loading activity recogniser: ST-GCN over the COCO-17 graph (seed 000)."""
