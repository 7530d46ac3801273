"""Issue 17's seven hand-made bugs, each put into a copy of the sources and run against the
fast tier: every one must make a unit test fail.

    python tests/seeded_bugs.py            # about 1 min per bug on 2 cores

Each bug is an exact text replacement in a copy of the tracked files (``git ls-files``) in
a temporary folder, so the working tree is never changed, even when interrupted. Prints one
line per bug (caught or not, the first failing test) and exits 1 if any bug goes uncaught.
Where the arithmetic has a numba kernel and a numpy twin, both are seeded, one at a time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

BUGS = [
    ("metrics Norms.feed: heading integrand e_heading**2 -> e_lat**2",
     "latcosim/results/metrics.py", "np.trapezoid(e_heading**2, l)", "np.trapezoid(e_lat**2, l)"),
    ("LFP learned term + (k_lp y + k_ld y') -> - (kernel)",
     "latcosim/kernels.py", "learned = learned + (gains[4 + k]", "learned = learned - (gains[4 + k]"),
    ("front tyre force: cos(delta) dropped (kernel)",
     "latcosim/kernels.py", "front = cf * (d - (vy_i + a * r_i) / v) * math.cos(d)",
     "front = cf * (d - (vy_i + a * r_i) / v)"),
    ("front tyre force: cos(delta) dropped (vehicle/bicycle.py)",
     "latcosim/vehicle/bicycle.py", "force_front = force_front * np.cos(delta)",
     "force_front = force_front"),
    ("DesiredPath.project: heading/curvature at the hint, not at the projected l (kernel)",
     "latcosim/kernels.py",
     "        out[0, j], out[1, j], out[2, j], out[3, j] = l, e_lat, heading, curvature",
     ("        _, _, heading, curvature = _interpolate_one(hint[j], samples, meta)\n"
      "        out[0, j], out[1, j], out[2, j], out[3, j] = l, e_lat, heading, curvature")),
    ("DesiredPath.track: heading/curvature at the hint (kernel)",
     "latcosim/kernels.py", "        e_heading = wrap(psi - heading)\n",
     ("        _, _, heading, curvature = _interpolate_one(hint[j], samples, meta)\n"
      "        e_heading = wrap(psi - heading)\n")),
    ("events _runs: an interval continuing from the previous log piece is not joined",
     "latcosim/results/events.py", "if a == 0 and current is not None:", "if False:"),
    ("error rates: r - kappa l_rate -> r - kappa vx (kernel)",
     "latcosim/kernels.py", "r - curvature * l_rate, l_rate", "r - curvature * vx, l_rate"),
    ("error rates: r - kappa l_rate -> r - kappa vx (vehicle/tracking.py)",
     "latcosim/vehicle/tracking.py", "e_heading=r - curvature * l_rate",
     "e_heading=r - curvature * vx"),
    ("steering ramp: the last RK4 stage uses the mid-step steering (kernel)",
     "latcosim/kernels.py", "d = start if i == 0 else (end if i == 3 else middle)",
     "d = start if i == 0 else middle"),
]
"""(what, file, exact text, replacement): each text occurs exactly once in its file."""

FAST_TIER = ["-m", "pytest", "-q", "-x", "-p", "no:randomly", "-p", "no:cacheprovider",
             "-m", "not integration and not slow"]


def copy_sources(target: Path) -> None:
    """Copy the tracked files of the repository into ``target``."""
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\n")
    for name in filter(None, files):
        source = ROOT / name
        if source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)


def main() -> int:
    uncaught = 0
    with tempfile.TemporaryDirectory(prefix="latcosim-seeded-") as folder:
        copy = Path(folder)
        copy_sources(copy)
        env = {**os.environ, "PYTHONPATH": str(copy), "NUMBA_CACHE_DIR": str(copy / ".numba")}
        for what, file, text, replacement in BUGS:
            path = copy / file
            original = path.read_text()
            if original.count(text) != 1:
                print(f"{what}: the text to replace occurs {original.count(text)} times in "
                      f"{file}; update tests/seeded_bugs.py")
                return 2
            path.write_text(original.replace(text, replacement))
            start = time.monotonic()
            run = subprocess.run([sys.executable, *FAST_TIER], cwd=copy, env=env,
                                 capture_output=True, text=True, check=False)
            path.write_text(original)
            failed = [line for line in run.stdout.splitlines()
                      if line.startswith(("FAILED", "ERROR"))]
            caught = run.returncode == 1 and failed
            uncaught += not caught
            print(f"{'caught' if caught else 'NOT CAUGHT'} ({time.monotonic() - start:.0f} s): "
                  f"{what}" + (f"\n    by {failed[0].split(' - ')[0][7:]}" if failed else
                               f"\n    pytest exit {run.returncode}"), flush=True)
    return 1 if uncaught else 0


if __name__ == "__main__":
    sys.exit(main())
