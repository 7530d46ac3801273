"""The network build scripts of ``sumo_nets/`` reproduce the committed networks.

Each script (with ``sumo_nets/builder.py``) is copied into a fresh folder of the same layout
and run there with netconvert; every file it writes must equal the committed one byte for
byte, the net file but for netconvert's ``generated on`` timestamp line.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NETS = ROOT / "sumo_nets"
GENERATED = {
    "highway": ["highway.nod.xml", "highway.edg.xml", "highway.con.xml", "highway.net.xml",
                "highway.rou.xml", "highway_traffic.rou.xml", "highway.sumocfg",
                "desired_path.toml"],
    "urban": ["urban.nod.xml", "urban.edg.xml", "urban.con.xml", "urban.net.xml",
              "urban.rou.xml", "urban_traffic.rou.xml", "urban.sumocfg", "desired_path.toml"],
    "test_track": ["test_track.nod.xml", "test_track.edg.xml", "test_track.net.xml",
                   "test_track.rou.xml", "desired_path.toml"],
}


def without_timestamp(text: str) -> str:
    """The text without netconvert's ``<!-- generated on ...`` line."""
    return "".join(line for line in text.splitlines(keepends=True)
                   if not line.startswith("<!-- generated on "))


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_build_script_reproduces_the_committed_network(name, tmp_path):
    (tmp_path / "sumo_nets" / name).mkdir(parents=True)
    shutil.copy(NETS / "builder.py", tmp_path / "sumo_nets" / "builder.py")
    script = tmp_path / "sumo_nets" / name / "build.py"
    shutil.copy(NETS / name / "build.py", script)
    subprocess.run([sys.executable, str(script)], check=True, capture_output=True,
                   cwd=tmp_path)
    for file in GENERATED[name]:
        built = (tmp_path / "sumo_nets" / name / file).read_text()
        committed = (NETS / name / file).read_text()
        if file.endswith(".net.xml"):
            built, committed = without_timestamp(built), without_timestamp(committed)
        assert built == committed, f"{name}/{file} differs from the committed file"
