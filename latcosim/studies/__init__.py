"""Studies of many runs: sweeps (plan, run, verdict maps) and the benchmark.

May import: ``latcosim.cosim``, ``latcosim.theory`` and every part below them.
"""
