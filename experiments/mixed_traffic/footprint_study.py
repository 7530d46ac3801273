"""What trucks on the next lane do around an FF platoon whose followers drift, and around
the same platoon under LFP (no drift): ``python experiments/mixed_traffic/footprint_study.py``.

A straight two-lane road (3.2 m lanes, built here by netconvert), a truck flow on the left
lane (lane 1), a 12-vehicle platoon on the right lane at 20 m/s whose desired path swerves
0.8 m to the left and back over 30 m (an obstacle avoided). FF followers amplify the swerve
(lateral string instability) and reach into the trucks' lane; LFP followers attenuate it.
SUMO's tripinfo gives each truck's time loss; latcosim's meta.json the contacts.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def build(folder: Path) -> dict:
    """Network, truck demand and the swerving desired path under ``folder``."""
    import sumolib

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "road.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="3000" y="0"/></nodes>')
    (folder / "road.edg.xml").write_text(
        '<edges><edge id="E" from="a" to="b" numLanes="2" speed="25" width="3.2"/></edges>')
    net = folder / "road.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(folder / "road.nod.xml"),
                    "-e", str(folder / "road.edg.xml"), "-o", str(net),
                    "--no-turnarounds", "true"], check=True, capture_output=True)
    (folder / "trucks.rou.xml").write_text(
        '<routes><vType id="truck" vClass="truck" length="12" width="2.55" maxSpeed="25" '
        'sigma="0" lcStrategic="-1"/><route id="r" edges="E"/>'
        '<flow id="trucks" type="truck" route="r" begin="0" end="200" period="4" '
        'departLane="1" departSpeed="max"/></routes>')
    (folder / "trucks.sumocfg").write_text(
        '<configuration><input><net-file value="road.net.xml"/>'
        '<route-files value="trucks.rou.xml"/></input></configuration>')
    centre = float(sumolib.net.readNet(str(net)).getLane("E_0").getShape()[0][1])
    x = np.arange(0.0, 3000.0, 1.0)
    bump = np.where((x > 800) & (x < 830), 0.4 * (1 - np.cos(2 * np.pi * (x - 800) / 30.0)), 0.0)
    np.savetxt(folder / "path.csv", np.column_stack([x, centre + bump]), delimiter=",",
               header="x,y", comments="", fmt="%.4f")
    return {"sumocfg": folder / "trucks.sumocfg", "polyline": folder / "path.csv"}


def run(files: dict, strategy: str, out: Path) -> dict:
    """One run; its contacts and the trucks' time loss [s]."""
    import latcosim

    tripinfo = out.with_suffix(".tripinfo.xml")
    result = latcosim.run({
        "road": {"sumocfg": str(files["sumocfg"]), "route": ["E"], "lane": 0,
                 "polyline": str(files["polyline"])},
        "platoon": {"vehicles": 12, "speed": 20.0, "spacing": 30.0, "start": 0.0,
                    "depart": 20.0},
        "controller": {"strategy": strategy},
        "simulation": {"sumo_options": ["--tripinfo-output", str(tripinfo),
                                        "--tripinfo-output.write-unfinished", "true"]},
        "output": {"directory": str(out.parent), "figures": False},
    }, out=out)
    trucks = [t for t in ET.parse(tripinfo).getroot() if t.get("vType") == "truck"]
    loss = np.array([float(t.get("timeLoss")) for t in trucks])
    summary = result.summary
    return {"strategy": strategy, "string_stable_e_lat": result.string_stable["e_lat"],
            "max_follower_abs_e_lat_m": float(summary["max_abs_e_lat"].max()),
            "contacts": result.meta["contacts"]["count"],
            "trucks": len(trucks), "trucks_delayed_over_1s": int((loss > 1.0).sum()),
            "truck_time_loss_mean_s": round(float(loss.mean()), 2),
            "truck_time_loss_max_s": round(float(loss.max()), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE.parents[1] / "results" /
                        "mixed_traffic" / "footprint_study")
    args = parser.parse_args()
    files = build(args.out / "scenario")
    rows = [run(files, s, args.out / s) for s in ("ff", "lfp")]
    for row in rows:
        print(json.dumps(row))
    (args.out / "runs.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
