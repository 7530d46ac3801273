"""A run's results: the log (recorder, store), the arc-length grid and L2 norms (metrics),
events, the labelled tables and their files (contract, exports, folder safety, reading back),
and the figures of a results folder.

May import: ``latcosim.config`` and every part below it.
"""
