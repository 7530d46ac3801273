"""The road: SUMO network reading, a route's lanes and edges, the desired path (smooth
arc-length curve, projection, curvature) and its drivable smoothing.

May import: the foundation and ``latcosim.vehicle``.
"""
