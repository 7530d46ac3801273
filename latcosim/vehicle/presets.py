"""Published vehicle parameter sets for ``vehicle.preset``; explicit ``[vehicle]`` keys
override a preset's values.

- ``lincoln_mkz``: the paper's Table I (also the defaults).
- ``rajamani_sedan``: the passenger sedan of R. Rajamani, *Vehicle Dynamics and Control*,
  2nd ed., Springer 2012, Ch. 2-3 lateral-control examples: m = 1573 kg, Iz = 2873 kg m^2,
  lf = 1.1 m, lr = 1.58 m, C_alpha = 80000 N/rad per tyre (160000 per axle).
- ``commonroad_ford_escort``, ``commonroad_bmw_320i``: CommonRoad vehicle models 1 and 2
  (M. Althoff, M. Koschi, S. Manzinger, "CommonRoad: Composable benchmarks for motion
  planning on roads", IEEE IV 2017; *CommonRoad: Vehicle Models*, 2020). Their single-track
  model's lateral force is ``mu C_S Fz alpha`` with a normalised stiffness ``C_S`` [1/rad]
  and ``mu = 1.0489``; the axle stiffness here is that at the static axle load,
  ``C = 1.0489 C_S m g l_other / (lf + lr)``.
"""

from __future__ import annotations

from latcosim.vehicle.tyres import GRAVITY

COMMONROAD_FRICTION = 1.0489


def _commonroad(mass, yaw_inertia, lf, lr, cs_front, cs_rear, length, width, max_steer):
    wheelbase = lf + lr
    return {
        "mass": mass, "yaw_inertia": yaw_inertia,
        "cg_to_front_axle": lf, "cg_to_rear_axle": lr,
        "cornering_front": COMMONROAD_FRICTION * cs_front * mass * GRAVITY * lr / wheelbase,
        "cornering_rear": COMMONROAD_FRICTION * cs_rear * mass * GRAVITY * lf / wheelbase,
        "length": length, "width": width, "max_steer": max_steer,
        "front_overhang": min(0.9, length - lf - 0.1),
    }


PRESETS: dict[str, dict[str, float]] = {
    "lincoln_mkz": {},
    "rajamani_sedan": {"mass": 1573.0, "yaw_inertia": 2873.0, "cg_to_front_axle": 1.1,
                       "cg_to_rear_axle": 1.58, "cornering_front": 160000.0,
                       "cornering_rear": 160000.0},
    # CommonRoad vehicle 1 (parameters_vehicle1): C_Sf = C_Sr = 20.89 1/rad.
    "commonroad_ford_escort": _commonroad(1225.887, 1538.853371, 0.88392, 1.50876, 20.89,
                                          20.89, 4.298, 1.674, 0.910),
    # CommonRoad vehicle 2 (parameters_vehicle2): C_Sf = C_Sr = 20.898084 1/rad.
    "commonroad_bmw_320i": _commonroad(1093.295, 1791.6, 1.156195, 1.422717, 20.898084,
                                       20.898084, 4.508, 1.610, 1.066),
}
