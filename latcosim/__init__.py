"""latcosim: SUMO co-simulation of platoon lateral control and lateral string stability."""

__version__ = "0.1.0"
