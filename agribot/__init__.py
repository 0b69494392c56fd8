"""agribot: behaviour-tree software for an agricultural transport-assist robot."""

__version__ = "0.1.0"
