"""Lateral control laws, independent of SUMO: a new law is one module here plus one entry
in :mod:`latcosim.controllers.registry`.

May import: the foundation, ``latcosim.information``, ``latcosim.road`` and ``latcosim.vehicle``.
"""
