"""Theory against a co-simulation: measured L2 ratios against the theory's bound, and the
co-simulated norms against the linear arc-length model driven by the same curvature.

Used by ``latcosim check RESULTS_DIR``; writes ``theory_check.csv`` and ``theory_check.json``
into the results folder.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from latcosim.config import run_config as configuration
from latcosim.exceptions import LatcosimError
from latcosim.results.exports import read_table as read_export_table
from latcosim.results.exports import table_file
from latcosim.results.folder import config_file_name
from latcosim.results.metrics import summarise
from latcosim.results.readback import ResultsError, folder_of, read_meta, read_table
from latcosim.results.tables import strict_json
from latcosim.theory.analysis import analyze
from latcosim.theory.linear_platoon import predecessor_arrays, predecessors_after_leaving, simulate

MILD_CURVATURE = 0.1
"""|kappa| [1/m] up to which the small-angle linear model is expected to hold (R >= 10 m);
the test track's 7.4 m hairpin at 10 m/s (1.4 g, steer 0.4 rad) is beyond it."""


def check(results: Path) -> dict:
    """Compare a results folder with the theory; returns the report (also written to disk)."""
    results = folder_of(results)
    meta = read_meta(results)
    config_file = results / config_file_name(meta)
    if not config_file.is_file():
        raise LatcosimError(f"{results} lacks {config_file.name}: give the folder of a "
                            "latcosim run")
    measured = read_table(results, "summary.csv")
    path = read_table(results, "path.csv")
    errors = read_table(results, "errors.csv")
    window = meta.get("window")
    if not (isinstance(window, dict) and all(isinstance(window.get(k), int | float)
                                             for k in ("start", "end"))):
        raise ResultsError(f"{results / 'meta.json'} has no window start and end: the file "
                           "is damaged, run again")
    if not meta.get("complete", False):
        raise ResultsError(f"{results} holds an incomplete run ({meta.get('message', '')}): "
                           "compare a complete one")
    config = configuration.load_file(config_file)
    try:
        return _check(results, config, meta, measured, path, errors)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ResultsError(f"cannot compare {results} with the theory: the tables do not fit "
                           f"together ({type(exc).__name__}: {exc})") from None


def _check(results: Path, config, meta: dict, measured: pd.DataFrame, path: pd.DataFrame,
           errors: pd.DataFrame) -> dict:
    gains, vx = config.controller, config.platoon.speed
    if gains.strategy not in ("ff", "lfp"):
        raise LatcosimError(f"latcosim check compares ff and lfp runs with their linear model; "
                            f"{results} ran '{gains.strategy}' (see latcosim analyze --strategy "
                            f"{gains.strategy})")
    window = meta["window"]
    inside = (path["l"] >= window["start"]) & (path["l"] <= window["end"])
    l, kappa = path["l"].to_numpy()[inside], path["curvature"].to_numpy()[inside]

    if "platoon" in measured and measured["platoon"].nunique() > 1:
        raise LatcosimError(f"{results} holds {measured['platoon'].nunique()} platoons: "
                            "check compares a run of one platoon with the theory")
    names = dict(zip(measured["index"], measured["vehicle"]))
    vehicles = config.platoon.vehicles
    relinked = _relinks(results, errors, vehicles)
    before = predecessor_arrays(relinked, l)
    linear = simulate(config.vehicle, vx, gains, vehicles, l, kappa, predecessors=before)
    linear = linear[linear["index"].isin(names)]         # the members that finished
    linear["vehicle"] = linear["index"].map(names)
    predicted = summarise(linear)
    paper = simulate(config.vehicle, vx, gains, vehicles, l, kappa, yaw_acceleration=False,
                     predecessors=before)
    paper = paper[paper["index"].isin(names)]
    paper["vehicle"] = paper["index"].map(names)
    paper_model = summarise(paper)
    # The same comparison before the first curve tighter than MILD_CURVATURE (on the test
    # track: the first 880 m, up to the hairpin), where angles stay small.
    tight = np.flatnonzero(np.abs(kappa) > MILD_CURVATURE)
    mild_until = l[tight[0]] if len(tight) else np.inf
    away = []
    for index, e in errors[errors["l"] < mild_until].groupby("index"):
        lin = linear[linear["index"] == index]
        predicted_e = np.interp(e["l"], lin["l"], lin["e_lat"])
        away.append(float(np.sqrt(np.sum(e["e_lat"] ** 2) / np.sum(predicted_e**2))) - 1.0)
    case = analyze(config.vehicle, vx, gains)["cases"][f"{gains.strategy}/{gains.output}"]
    bound = case["hinf"]

    table = pd.DataFrame({
        "vehicle": measured["vehicle"],
        "index": measured["index"],
        "l2_e_lat": measured["l2_e_lat"],
        "l2_e_lat_linear": predicted["l2_e_lat"].to_numpy(),
        "ratio_e_lat": measured["ratio_e_lat"],
        "ratio_e_lat_linear": predicted["ratio_e_lat"].to_numpy(),
        "l2_e_lat_paper_model": paper_model["l2_e_lat"].to_numpy(),
        "bound": bound,
    })
    table["relative_difference"] = table["l2_e_lat"] / table["l2_e_lat_linear"] - 1.0
    table["relative_difference_before_tight_curve"] = away
    ratios = table["ratio_e_lat"].iloc[1:]
    report = {
        "case": f"{gains.strategy}/{gains.output}",
        "bound": bound,
        "bound_relation": case["relation"],
        "ratios_within_bound": None if bound is None else bool((ratios <= bound).all()),
        "relinked": {names.get(i, f"index {i}"): [
            {"from_l": step_l, "predecessor": names.get(j, f"index {j}")}
            for step_l, j in chain[1:]] for i, chain in relinked.items()},
        "max_abs_relative_difference": float(np.max(np.abs(table["relative_difference"]))),
        "mild_curvature": MILD_CURVATURE,
        "mild_until_l": float(mild_until),
        "max_abs_relative_difference_mild_curves": float(
            np.max(np.abs(table["relative_difference_before_tight_curve"]))),
        "max_abs_relative_difference_paper_model": float(
            np.max(np.abs(table["l2_e_lat"] / table["l2_e_lat_paper_model"] - 1.0))),
        "vehicles": table.to_dict(orient="records"),
    }
    table.to_csv(results / "theory_check.csv", index=False)
    (results / "theory_check.json").write_text(
        json.dumps(strict_json(report), indent=2, allow_nan=False) + "\n")
    return report


def _relinks(results: Path, errors: pd.DataFrame, vehicles: int) -> dict:
    """Followers re-linked to an earlier member after a member left (``member_left``
    events): ``index -> [(l_from, predecessor), ...]``, the switch at the follower's arc
    length when its predecessor left."""
    if not table_file(results, "events").is_file():
        return {}
    events = read_export_table(results, "events")
    events = events[events["kind"] == "member_left"]
    if events.empty:
        return {}
    trajectory = read_export_table(results, "trajectory", columns=["t", "vehicle", "index", "l"])
    index_of = dict(zip(trajectory["vehicle"], trajectory["index"]))
    left_at = {int(index_of[v]): float(t) for v, t in zip(events["vehicle"], events["t"])
               if v in index_of}

    def arc_length_at(index: int, t: float) -> float:
        rows = trajectory[(trajectory["index"] == index) & (trajectory["t"] >= t - 1e-9)]
        return float(rows["l"].iloc[0]) if len(rows) else float("nan")

    return predecessors_after_leaving(vehicles, left_at, arc_length_at)


def report_text(report: dict) -> str:
    """Plain-text table of :func:`check`."""
    table = pd.DataFrame(report["vehicles"])
    bound = report["bound"]
    if bound is None:
        table = table.drop(columns="bound")
    lines = [table.to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="-")]
    if bound is None:
        lines.append(f"case {report['case']}: no finite bound on the ratios (the relation is "
                     "unbounded: see latcosim analyze), so the ratios are not checked against "
                     "one")
    else:
        lines.append(f"case {report['case']}: bound on ratios = {bound:.6g}; ratios within "
                     f"bound: {str(report['ratios_within_bound']).lower()}")
    for vehicle, steps in report.get("relinked", {}).items():
        for step in steps:
            lines.append(f"{vehicle} follows {step['predecessor']} from l = "
                         f"{step['from_l']:.1f} m (a member left); the linear model does too")
    lines.append("co-simulation vs linear model (yaw acceleration included), l2_e_lat: max "
                 f"|relative difference| = {100 * report['max_abs_relative_difference']:.2f} % "
                 f"over the window, {100 * report['max_abs_relative_difference_mild_curves']:.2f}"
                 f" % before the first curve with |kappa| > {report['mild_curvature']} 1/m "
                 f"(l < {report['mild_until_l']:.0f} m); against the paper's "
                 f"model (no yaw acceleration): "
                 f"{100 * report['max_abs_relative_difference_paper_model']:.2f} %")
    return "\n".join(lines)
