"""The vehicle: planar bicycle models (dynamic with linear or Fiala tyres, kinematic), the
tyre forces, published parameter sets, tracking errors and the body as an oriented rectangle.

May import: the foundation (``latcosim.exceptions``, ``latcosim.ranges``, ``latcosim.kernels``).
"""
