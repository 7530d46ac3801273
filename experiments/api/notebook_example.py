"""The Python API in a few lines, as one would use it in a notebook.

Run: python experiments/api/notebook_example.py [OUT_DIR]      (about 15 s; writes OUT_DIR,
default results/api_example). A test executes it (tests/integration/test_api.py).
"""

import sys
from pathlib import Path

import latcosim

HERE = Path(__file__).resolve().parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parent.parent / "results" / "api_example"

# the paper's LFP experiment with 4 vehicles, written where the CLI would write it
run = latcosim.run(HERE.parent / "paper_lfp.toml", overrides={"platoon.vehicles": 4}, out=out)
print(run.summary[["vehicle", "l2_e_lat", "ratio_e_lat"]].to_string(index=False))
print("string stable:", run.string_stable)

# the largest lateral error of each vehicle on the window, with pandas
print(run.errors.groupby("vehicle")["e_lat"].agg(lambda e: e.abs().max()))

# what the theory says for the same config: the LFP lateral map's Hinf norm
theory = latcosim.analyze(HERE.parent / "paper_lfp.toml")
print("lfp/e_lat hinf:", theory["cases"]["lfp/e_lat"]["hinf"])

# back from disk, and its figures
again = latcosim.load(out)
assert again.string_stable == run.string_stable
print("figures:", [p.name for p in again.plot()])
