"""The frequency-domain theory in the arc-length domain: the model, the paper's four cases,
the baseline laws, design maps, the linear platoon, theory against a co-simulation, and
their figures.

May import: ``latcosim.results`` and every part below it (not ``latcosim.cosim``).
"""
