"""Tests of latcosim.results.plots on a synthetic results folder (no SUMO)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from latcosim.exceptions import LatcosimError
from latcosim.results.plots import plot_results

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = ("paths.png", "lateral_error.png", "heading_error.png", "l2_norms.png")
RADIUS = 50.0  # Radius of the synthetic circular path [m]
VX = 10.0  # Speed of every vehicle [m/s]


def _write_results(folder: Path, growth: float, strategy: str) -> Path:
    """Write a 3-vehicle results folder on a circle; errors scale by ``growth`` per vehicle."""
    folder.mkdir(parents=True, exist_ok=True)
    lap = 2 * np.pi * RADIUS
    l = np.linspace(0.0, lap, 400, endpoint=False)
    theta = l / RADIUS
    pd.DataFrame({"l": l, "x": RADIUS * np.cos(theta), "y": RADIUS * np.sin(theta),
                  "heading": theta + np.pi / 2, "curvature": 1.0 / RADIUS}
                 ).to_csv(folder / "path.csv", index=False)

    traj, errs, summary = [], [], []
    for index in (1, 2, 3):
        scale = growth ** (index - 1)
        e_lat = 0.2 * scale * np.sin(4 * theta)
        e_heading = 0.02 * scale * np.cos(4 * theta)
        t = l / VX
        r = RADIUS + e_lat
        common = {"vehicle": f"veh{index}", "index": index, "l": l, "e_lat": e_lat,
                  "e_heading": e_heading, "steer": 0.05 + 0.01 * e_lat, "speed": VX, "t": t}
        traj.append(pd.DataFrame({**common, "x": r * np.cos(theta), "y": r * np.sin(theta),
                                  "heading": theta + np.pi / 2 + e_heading, "off_road": False}))
        errs.append(pd.DataFrame(common))
        dl = l[1] - l[0]
        l2_e_lat = float(np.sqrt(np.sum(e_lat**2) * dl))
        l2_e = float(np.sqrt(np.sum(e_lat**2 + e_heading**2) * dl))
        summary.append({"vehicle": f"veh{index}", "index": index, "l2_e_lat": l2_e_lat,
                        "l2_e": l2_e, "max_abs_e_lat": float(np.abs(e_lat).max())})
    pd.concat(traj).to_csv(folder / "trajectory.csv", index=False)
    pd.concat(errs).to_csv(folder / "errors.csv", index=False)
    table = pd.DataFrame(summary)
    table["ratio_e_lat"] = table["l2_e_lat"] / table["l2_e_lat"].shift()
    table["ratio_e"] = table["l2_e"] / table["l2_e"].shift()
    table.to_csv(folder / "summary.csv", index=False)
    stable = growth < 1
    meta = {"string_stable": {"e_lat": stable, "e": stable}, "complete": True,
            "config": {"controller": {"strategy": strategy}}}
    (folder / "meta.json").write_text(json.dumps(meta), encoding="utf-8")
    return folder


@pytest.fixture
def drawn(monkeypatch):
    """The figures as they are saved, by file path (their artists hold the drawn data)."""
    from matplotlib.figure import Figure

    figures: dict[Path, Figure] = {}
    original = Figure.savefig

    def keep(self, fname, *args, **kwargs):
        figures[Path(fname)] = self
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    return figures


def assert_draws(figures: dict, folder: Path, errors: pd.DataFrame, summary: pd.DataFrame,
                 path: pd.DataFrame, verdict: str, strategy: str) -> None:
    """Each figure shows the tables' own values: one line per vehicle of e_lat and e_heading
    over l, one bar per vehicle of each norm, the path, and the verdict in the titles."""
    for name, column in (("lateral_error.png", "e_lat"), ("heading_error.png", "e_heading")):
        ax = figures[folder / name].axes[0]
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert sorted(lines) == [f"vehicle {i}" for i in sorted(errors["index"].unique())]
        for index, rows in errors.groupby("index"):
            line = lines[f"vehicle {index}"]
            np.testing.assert_allclose(line.get_xdata(), rows["l"])
            np.testing.assert_allclose(line.get_ydata(), rows[column])
        assert verdict in ax.get_title() and strategy.upper() in ax.get_title()
    norms = figures[folder / "l2_norms.png"].axes
    for ax, column in zip(norms[:2], ("l2_e_lat", "l2_e")):
        heights = [bar.get_height() for bar in ax.patches]
        np.testing.assert_allclose(heights, summary.sort_values("index")[column])
        assert verdict in ax.get_title()
    paths = figures[folder / "paths.png"].axes[0].get_lines()
    assert any(len(line.get_xdata()) == len(path)
               and np.allclose(line.get_xdata(), path["x"])
               and np.allclose(line.get_ydata(), path["y"]) for line in paths)


@pytest.mark.slow
@pytest.mark.parametrize(("growth", "strategy"), [(0.7, "lfp"), (1.4, "ff")])
def test_plot_results_draws_the_tables(tmp_path: Path, drawn, growth: float,
                                       strategy: str) -> None:
    results = _write_results(tmp_path / "run", growth, strategy)
    written = plot_results(results)
    assert [p.name for p in written] == list(FIGURES)
    for name in FIGURES:
        assert (results / "figures" / name).read_bytes()[:8] == PNG_MAGIC
    verdict = "not string stable" if growth > 1 else "string stable"
    assert_draws(drawn, results / "figures", pd.read_csv(results / "errors.csv"),
                 pd.read_csv(results / "summary.csv"), pd.read_csv(results / "path.csv"),
                 verdict, strategy)
    if growth < 1:
        assert all("not string stable" not in ax.get_title()
                   for ax in drawn[results / "figures" / "l2_norms.png"].axes[:2])


@pytest.mark.slow
def test_plot_results_custom_out_dir_and_missing_meta(tmp_path: Path) -> None:
    results = _write_results(tmp_path / "run", 0.7, "lfp")
    (results / "meta.json").unlink()
    out = tmp_path / "figs"
    written = plot_results(results, out)
    assert all(p.parent == out and p.is_file() for p in written)


def test_plot_results_missing_summary_raises(tmp_path: Path) -> None:
    results = _write_results(tmp_path / "run", 0.7, "lfp")
    (results / "summary.csv").unlink()
    with pytest.raises(LatcosimError, match="summary.csv is missing"):
        plot_results(results)


@pytest.mark.slow
def test_plot_results_of_several_platoons_draws_each_one(tmp_path: Path, drawn) -> None:
    """Two platoons in one folder: one set of figures per platoon, each titled with its own
    strategy and verdict, and only its own vehicles drawn."""
    lfp = _write_results(tmp_path / "a", 0.7, "lfp")
    ff = _write_results(tmp_path / "b", 1.4, "ff")
    run = tmp_path / "run"
    run.mkdir()
    for name in ("trajectory.csv", "errors.csv", "summary.csv"):
        tables = [pd.read_csv(folder / name).assign(platoon=k) for k, folder in
                  ((1, lfp), (2, ff))]
        tables[1]["vehicle"] = "p2." + tables[1]["vehicle"]
        pd.concat(tables).to_csv(run / name, index=False)
    (run / "path.csv").write_bytes((lfp / "path.csv").read_bytes())
    meta = {"complete": True, "config": {"controller": {"strategy": "lfp"}},
            "string_stable": {"e_lat": False, "e": False},
            "platoons": [{"platoon": 1, "group": 1, "strategy": "lfp",
                          "string_stable": {"e_lat": True, "e": True}},
                         {"platoon": 2, "group": 1, "strategy": "ff",
                          "string_stable": {"e_lat": False, "e": False}}]}
    (run / "meta.json").write_text(json.dumps(meta), encoding="utf-8")
    written = plot_results(run)
    assert sorted({p.parent.name for p in written}) == ["platoon_1", "platoon_2"]
    assert len(written) == 2 * len(FIGURES)
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in written)
    for number, folder, verdict, strategy in ((1, lfp, "string stable", "lfp"),
                                              (2, ff, "not string stable", "ff")):
        assert_draws(drawn, run / "figures" / f"platoon_{number}",
                     pd.read_csv(folder / "errors.csv"), pd.read_csv(folder / "summary.csv"),
                     pd.read_csv(folder / "path.csv"), verdict, strategy)


@pytest.mark.slow
@pytest.mark.parametrize(("file_format", "magic"), [("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_plot_results_other_formats(tmp_path: Path, file_format: str, magic: bytes) -> None:
    results = _write_results(tmp_path / "run", 0.7, "lfp")
    written = plot_results(results, file_format=file_format)
    assert [p.suffix for p in written] == [f".{file_format}"] * 4
    assert all(p.read_bytes()[:len(magic)] == magic for p in written)
    with pytest.raises(ValueError, match="png, pdf, svg"):
        plot_results(results, file_format="jpg")


@pytest.mark.parametrize(("growth", "strategy", "vehicle"), [(1.4, "ff", 3), (0.7, "lfp", 1)])
@pytest.mark.parametrize("amplitude", [1.0, 0.01])
def test_zoom_follows_the_largest_error_sized_to_it(growth, strategy, vehicle, amplitude):
    from latcosim.results.plots import ZOOM_MARGIN, _zoom_targets

    l = np.linspace(0.0, 300.0, 3001)
    rows = []
    for index in (1, 2, 3):
        bump = amplitude * growth ** (index - 1) * np.exp(-((l - 100.0 * index) / 5.0) ** 2)
        rows.append(pd.DataFrame({"index": index, "l": l, "e_lat": bump}))
    errors = pd.concat(rows)
    meta = {"config": {"controller": {"strategy": strategy}}}
    first = _zoom_targets(errors, meta)[0]
    assert first["index"] == vehicle and first["l"] == pytest.approx(100.0 * vehicle, abs=0.1)
    peak = amplitude * growth ** (vehicle - 1)
    # the bumps are positive: the band spans the path (0) to the peak, centred between
    assert first["half"] == pytest.approx(max(ZOOM_MARGIN * peak, 0.002), rel=1e-3)
    assert first["offset"] == pytest.approx(peak / 2.0, rel=1e-3)
    targets = _zoom_targets(errors, meta)
    if vehicle != 1:           # the leader's largest error is elsewhere: a second zoom
        assert [t["index"] for t in targets] == [vehicle, 1]


def test_styles_stay_distinct_for_many_vehicles() -> None:
    from latcosim.results.plots import _styles

    styles = _styles(np.arange(1, 41))
    pairs = {(s["color"], s["linestyle"]) for s in styles.values()}
    assert len(pairs) == 40
    assert all(styles[i]["color"] != styles[i + 1]["color"] for i in range(1, 40))
    # a vehicle keeps its style when another one is missing (the L2 bars of the finished)
    assert _styles([1, 2, 4])[4] == styles[4]


def test_titles_name_the_output_in_full() -> None:
    from latcosim.results.plots import _title

    meta = {"string_stable": {"e_lat": True, "e": False}}
    assert "y = e = (e_lat, e_heading): not string stable" in _title("x", meta, "e")
    assert "y = e_lat: string stable" in _title("x", meta, "e_lat")
    broken = {"string_stable": None, "verdict_reason": "chain broken: v3 lost"}
    assert "no verdict (chain broken)" in _title("x", broken, "e_lat")


def test_a_lost_member_gets_a_hatched_bar_and_a_marked_line_end() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from latcosim.results.plots import _hatch_missing, _mark_line_ends, _verdict

    meta = {"members": {
        "v1": {"fate": "finished", "index": 1, "platoon": 1, "t": 9.0, "l": 90.0},
        "v2": {"fate": "lost", "reason": "route end", "index": 2, "platoon": 1, "t": 5.0,
               "l": 40.0},
        "v3": {"fate": "finished", "index": 3, "platoon": 1, "t": 9.0, "l": 50.0}},
        "string_stable": None, "verdict_reason": "chain broken: v2 lost (route end)"}
    summary = pd.DataFrame({"vehicle": ["v1", "v3"], "index": [1, 3], "l2_e_lat": [1.0, 0.5],
                            "platoon": [1, 1]})
    _, ax = plt.subplots()
    ax.bar(summary["index"], summary["l2_e_lat"])
    _hatch_missing(ax, summary, meta)
    hatched = [p for p in ax.patches if p.get_hatch()]
    assert len(hatched) == 1
    assert hatched[0].get_x() + hatched[0].get_width() / 2 == pytest.approx(2.0)
    assert any("v2 lost: route end" in t.get_text() for t in ax.texts)
    trajectory = pd.DataFrame({"vehicle": ["v2"] * 3 + ["v1"], "t": [1.0, 2.0, 3.0, 1.0],
                               "x": [0.0, 1.0, 2.5, 7.0], "y": [0.0, 0.5, 1.5, 7.0]})
    _fig, ax = plt.subplots()
    _mark_line_ends([ax], trajectory, meta)
    (end,) = ax.lines
    assert (end.get_xdata()[0], end.get_ydata()[0]) == (2.5, 1.5)
    assert _verdict(meta, "e_lat") == "no verdict (chain broken)"
    plt.close("all")
