"""seiko-drake: SEIKO multi-contact whole-body force control for position-controlled
humanoids, on Drake (Rouxel, Ivaldi, Mouret, RA-L 2024)."""

__version__ = "0.1.0"
