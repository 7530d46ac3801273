"""latcosim: SUMO co-simulation of platoon lateral control and lateral string stability.

The Python API (imported on first use, so ``import latcosim`` stays light)::

    import latcosim
    r = latcosim.run("experiments/paper_lfp.toml", overrides={"platoon.vehicles": 8})
    r.summary, r.errors, r.trajectory, r.events, r.path    # pandas DataFrames
    r.string_stable                                        # {"e_lat": ..., "e": ...}
    r.save("results/lfp_8"); r.plot()                      # the CLI's folder, its figures
    latcosim.load("results/lfp_8")                         # the same, from disk
    latcosim.analyze("experiments/paper_lfp.toml")         # the theory, as a dict
    latcosim.sweep("experiments/sweeps/lfp_speed_gain.toml", workers=2).summary

See :mod:`latcosim.api`.
"""

__version__ = "0.1.0"

__all__ = ["Run", "Sweep", "analyze", "load", "run", "sweep"]


def __getattr__(name: str):
    if name in __all__:
        from latcosim import api

        return getattr(api, name)
    raise AttributeError(f"module 'latcosim' has no attribute '{name}'")


def __dir__():
    return sorted([*globals(), *__all__])
