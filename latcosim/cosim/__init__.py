"""The co-simulation: the one adapter to SUMO, the loop, groups of platoons, how a platoon
gets onto the road (formation, platoon, routes), what happens around it (surroundings,
footprint), and assembling a run's results.

May import: ``latcosim.results`` and every part below it (not ``latcosim.theory``).
"""
