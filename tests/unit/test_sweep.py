"""Tests of latcosim.studies.sweep_plan (no SUMO): sweep files, expansion, identities,
validation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from latcosim.config import run_config as configuration
from latcosim.config.run_config import parse_override
from latcosim.exceptions import LatcosimError
from latcosim.studies.sweep_plan import config_hash, expand, load_sweep, render, toml_literal
from latcosim.studies.sweep_run import _verdict, summary_table

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "experiments" / "paper_lfp.toml"


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    file = folder / name
    file.write_text(text)
    return file


def sweep_file(folder: Path, body: str, out: str = "out") -> Path:
    return write(folder, f'base = "{BASE}"\nout = "{out}"\n{body}')


GRID = """
seeds = [1, 2]
[grid]
"platoon.speed" = [6.0, 8.0, 10.0]
"controller.k_lp" = [[-0.1], [0.0]]
[[points]]
"platoon.vehicles" = 4
[[points]]
"platoon.vehicles" = 3
"platoon.speed" = 12.0
[set]
"platoon.vehicles" = 5
"""


def test_grid_seeds_and_points_expand_to_their_product_and_union(tmp_path):
    points = expand(load_sweep(sweep_file(tmp_path, GRID)))
    assert len(points) == (3 * 2 + 2) * 2
    grid = points[:12]
    # The first grid key is outermost, seeds innermost.
    assert [dict(p.params)["platoon.speed"] for p in grid[:4]] == [6.0] * 4
    assert [dict(p.params)["controller.k_lp"] for p in grid[:4]] == [[-0.1]] * 2 + [[0.0]] * 2
    assert [p.seed for p in points] == [1, 2] * 8
    assert {dict(p.params)["platoon.vehicles"] for p in grid} == {5}  # from [set]
    explicit = points[12:]
    assert [dict(p.params)["platoon.vehicles"] for p in explicit] == [4, 4, 3, 3]  # over [set]
    # A key an explicit point leaves alone has the base's value in the table.
    assert [dict(p.params)["platoon.speed"] for p in explicit] == [10.0, 10.0, 12.0, 12.0]
    for point in points:
        config = configuration.load_file(point.base, list(point.overrides))
        params = dict(point.params)
        assert config.platoon.speed == params["platoon.speed"]
        assert config.platoon.vehicles == params["platoon.vehicles"]
        assert config.simulation.seed == point.seed
        assert config.output.figures is False  # off unless [set] says so
        assert config_hash(config) == point.hash
        assert Path(point.run_dir) == tmp_path / "out" / "runs" / point.hash
    assert len({p.hash for p in points}) == len(points)


def test_without_grid_or_points_the_sweep_is_the_base(tmp_path):
    points = expand(load_sweep(sweep_file(tmp_path, "")))
    assert len(points) == 1 and points[0].params == ()
    assert points[0].seed == configuration.load_file(BASE).simulation.seed


def test_a_top_level_list_key_can_be_swept(tmp_path):
    body = '[grid]\ncut_ins = [[], [{time = 3.0, behind = 2}]]'
    points = expand(load_sweep(sweep_file(tmp_path, body)))
    configs = [configuration.load_file(p.base, list(p.overrides)) for p in points]
    assert [len(c.cut_ins) for c in configs] == [0, 1] and configs[1].cut_ins[0].behind == 2
    cells = [render(dict(p.params)["cut_ins"]) for p in points]
    assert cells[0] == "[]" and cells[1].startswith("[{ time = 3.0, behind = 2")


def test_unquoted_dotted_keys_are_the_same_keys(tmp_path):
    quoted = expand(load_sweep(sweep_file(tmp_path, '[grid]\n"platoon.speed" = [6.0, 8.0]')))
    bare = expand(load_sweep(sweep_file(tmp_path, "[grid]\nplatoon.speed = [6.0, 8.0]")))
    assert [p.hash for p in quoted] == [p.hash for p in bare]


def test_hash_ignores_the_output_section_but_not_a_swept_value():
    config = configuration.load_file(BASE)
    same = configuration.load_file(BASE, ["output.directory='/elsewhere'", "output.figures=false",
                                          "output.grid_spacing=0.2"])
    other = configuration.load_file(BASE, ["controller.k_lp=[-0.05]"])
    assert config_hash(config) == config_hash(same)
    assert config_hash(config) != config_hash(other)
    assert config_hash(config) == config_hash(configuration.load_file(BASE))  # stable
    assert len(config_hash(config)) == 12 and int(config_hash(config), 16) >= 0


def test_hash_is_stable_across_sweep_folders(tmp_path):
    one = expand(load_sweep(sweep_file(tmp_path, GRID, out="a")))
    two = expand(load_sweep(sweep_file(tmp_path, GRID, out="b")))
    assert [p.hash for p in one] == [p.hash for p in two]
    assert one[0].run_dir != two[0].run_dir


@pytest.mark.parametrize("value", [6.0, 0.1, 1e-7, -3, True, "lfp", 'a "quoted" \\ word',
                                   [-0.1], [0.06, 0.96], [], ["E1", "E2"],
                                   [{"time": 3.0, "behind": 2}], {"a": 1, "b c": [1.5]}])
def test_values_render_as_toml_that_set_parses_back(value):
    keys, parsed = parse_override(f"section.key={toml_literal(value)}")
    assert keys == ["section", "key"]
    assert parsed == value and type(parsed) is type(value)


def test_list_parameters_render_as_their_element_or_text():
    assert render([-0.1]) == -0.1
    assert render([-0.1, 0.0]) == "[-0.1, 0.0]"
    assert render(6.0) == 6.0 and render("lfp") == "lfp"


def test_relative_paths_resolve_against_the_sweep_file(tmp_path):
    folder = tmp_path / "sweeps"
    folder.mkdir()
    (tmp_path / "my.net.xml").write_text("<net/>")
    (tmp_path / "base.toml").write_text('[road]\nnet = "other.net.xml"\nroute = ["a"]\n')
    file = write(folder, 'base = "../base.toml"\nout = "o"\n'
                         '[grid]\n"road.net" = ["../my.net.xml"]\n', name="s.toml")
    sweep = load_sweep(file)
    assert sweep.base == tmp_path / "base.toml"
    assert sweep.out == folder / "o"
    point = expand(sweep)[0]
    assert dict(point.params)["road.net"] == str(tmp_path / "my.net.xml")
    assert f"road.net={toml_literal(str(tmp_path / 'my.net.xml'))}" in point.overrides


@pytest.mark.parametrize("body, needle", [
    ("gird = 1", "unknown sweep key 'gird'"),
    ("[grid]\n\"platoon.speed\" = 6.0", "non-empty list"),
    ("[grid]\n\"platoon.speed\" = []", "non-empty list"),
    ("seeds = [1, 1]", "seeds"),
    ("seeds = [1.5]", "seeds"),
    ("seeds = [1]\n[grid]\n\"simulation.seed\" = [3]", "simulation.seed"),
    ("[grid]\n\"platoon..speed\" = [6.0]", "'platoon..speed' is not a dotted config key"),
    ("[grid]\nspeed = [6.0]", "unknown config key 'speed'"),
    ("[grid]\n\"output.directory\" = [\"x\"]", "output.directory"),
    ("[grid]\n\"platoon.speed\" = [6.0]\n[set]\n\"platoon.speed\" = 8.0", "both [grid] and [set]"),
    ("points = 3", "points"),
])
def test_bad_sweep_files_raise_one_line_naming_the_problem(tmp_path, body, needle):
    with pytest.raises(LatcosimError) as info:
        expand(load_sweep(sweep_file(tmp_path, body)))
    message = str(info.value)
    assert needle in message and "\n" not in message


def test_missing_base_out_or_file(tmp_path):
    with pytest.raises(LatcosimError, match="base"):
        load_sweep(write(tmp_path, 'out = "o"'))
    with pytest.raises(LatcosimError, match="out"):
        load_sweep(write(tmp_path, f'base = "{BASE}"'))
    assert load_sweep(write(tmp_path, f'base = "{BASE}"'), out=tmp_path / "o").out == (
        tmp_path / "o")
    with pytest.raises(LatcosimError, match="not found"):
        load_sweep(tmp_path / "none.toml")
    with pytest.raises(LatcosimError, match="base config not found"):
        expand(load_sweep(write(tmp_path, 'base = "nope.toml"\nout = "o"')))


@pytest.mark.parametrize("grid, needle", [
    ('"platoon.vehicels" = [3, 4]', "platoon.vehicels"),
    ('"platoon.speed" = [6.0, -1.0]', "platoon.speed must be positive"),
    ('"controller.k_lp" = [[-0.1], [-0.1, 0.0]]', "controller.k_lp"),
    ('"controler.k_lp" = [[-0.1]]', "controler"),
])
def test_a_bad_point_fails_the_sweep_before_anything_runs(tmp_path, grid, needle):
    file = sweep_file(tmp_path, f"[grid]\n{grid}")
    with pytest.raises(LatcosimError) as info:
        expand(load_sweep(file))
    assert needle in str(info.value) and "sweep point" in str(info.value)
    assert not (tmp_path / "out").exists()


def test_bad_point_through_the_command_line_exits_2_with_one_line(tmp_path, capsys):
    from latcosim.cli import main

    file = sweep_file(tmp_path, '[grid]\n"platoon.speed" = [6.0]\n"platoon.vehicels" = [3]')
    assert main(["sweep", str(file), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "platoon.vehicels" in err[0]
    assert not (tmp_path / "out").exists()


def test_two_points_of_the_same_run_are_rejected(tmp_path):
    file = sweep_file(tmp_path, '[grid]\n"platoon.speed" = [6.0, 6]')
    with pytest.raises(LatcosimError, match="same run"):
        expand(load_sweep(file))


def test_dry_run_lists_the_points(tmp_path, capsys):
    from latcosim.cli import main

    assert main(["sweep", str(sweep_file(tmp_path, GRID)), "--dry-run"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 17 and "16 points" in out[-1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("stable, expected", [
    ({"e_lat": True, "e": False}, (True, False)),
    (None, (None, None)),
    ({"platoon_1": {"e_lat": True, "e": True}, "platoon_2": {"e_lat": False, "e": True}},
     (False, True)),
    ({"platoon_1": {"e_lat": True}, "platoon_2": None}, (True, None)),
    ("garbage", (None, None)),
])
def test_verdicts_of_one_or_several_platoons(stable, expected):
    assert (_verdict(stable, "e_lat"), _verdict(stable, "e")) == expected


def test_summary_rows_per_vehicle_with_any_extra_columns(tmp_path):
    points = expand(load_sweep(sweep_file(tmp_path, '[grid]\n"controller.k_lp" = [[-0.1], [0.0]]')))
    ok, failed = points
    run = Path(ok.run_dir)
    run.mkdir(parents=True)
    pd.DataFrame({"vehicle": ["v1", "v2", "v3"], "index": [1, 2, 3], "platoon": [1, 1, 1],
                  "ratio_e_lat": [float("nan"), 0.5, 0.8], "hash": ["x", "y", "z"]}).to_csv(
        run / "summary.csv", index=False)
    (run / "meta.json").write_text(json.dumps({"string_stable": {"e_lat": True, "e": False}}))
    records = {ok.hash: {"status": "ok", "error": "", "wall_time_s": 1.0},
               failed.hash: {"status": "failed", "error": "boom", "wall_time_s": 0.1}}
    table = summary_table(points, records)
    assert list(table.columns[:7]) == ["controller.k_lp", "seed", "hash", "status", "error",
                                       "wall_time_s", "vehicle"]
    assert len(table) == 4
    rows = table[table["hash"] == ok.hash]
    assert list(rows["controller.k_lp"]) == [-0.1] * 3
    assert list(rows["platoon"]) == [1, 1, 1] and list(rows["run_hash"]) == ["x", "y", "z"]
    assert (rows["max_ratio_e_lat"] == 0.8).all()
    assert rows["string_stable_e_lat"].all() and not rows["string_stable_e"].any()
    bad = table[table["hash"] == failed.hash].iloc[0]
    assert bad["status"] == "failed" and bad["error"] == "boom"
    assert pd.isna(bad["ratio_e_lat"]) and pd.isna(bad["max_ratio_e_lat"])


def synthetic_sweep(folder: Path, keys: list[str]) -> Path:
    """A sweep folder with two seeds per point; (8.0, -0.1) unstable in seed 2, (8.0, 0.0)
    failed in both seeds."""
    rows = []
    for speed in (6.0, 8.0):
        for k_lp in (-0.1, 0.0):
            for seed in (1, 2):
                failed = (speed, k_lp) == (8.0, 0.0)
                ratio = 1.2 if (speed, k_lp, seed) == (8.0, -0.1, 2) else 0.6 + k_lp
                digest = f"{speed}{k_lp}{seed}"
                for index in (1, 2):
                    rows.append({"platoon.speed": speed, "controller.k_lp": k_lp, "seed": seed,
                                 "hash": digest, "status": "failed" if failed else "ok",
                                 "index": index,
                                 "ratio_e_lat": np.nan if failed or index == 1 else ratio,
                                 "ratio_e": np.nan if failed or index == 1 else 0.9,
                                 "string_stable_e_lat": None if failed else ratio < 1.0,
                                 "string_stable_e": None if failed else True})
    pd.DataFrame(rows).to_csv(folder / "sweep_summary.csv", index=False)
    (folder / "sweep.json").write_text(json.dumps({"sweep": {"parameters": keys}}))
    return folder


def test_verdict_cells_aggregate_seeds_and_mark_failures(tmp_path):
    from latcosim.studies.sweep_plots import aggregate, per_point

    summary = pd.read_csv(synthetic_sweep(tmp_path, []) / "sweep_summary.csv")
    keys = ["platoon.speed", "controller.k_lp"]
    cells = aggregate(per_point(summary, keys), keys).set_index(keys)
    assert len(cells) == 4 and (cells["runs"] == 2).all()
    assert cells.loc[("6.0", "-0.1"), "stable_e_lat"] == 1.0
    assert cells.loc[("8.0", "-0.1"), "stable_e_lat"] == 0.5
    assert cells.loc[("8.0", "-0.1"), "max_ratio_e_lat"] == 1.2
    assert cells.loc[("8.0", "0.0"), "failed"] == 2
    assert np.isnan(cells.loc[("8.0", "0.0"), "max_ratio_e_lat"])


@pytest.mark.slow
@pytest.mark.parametrize("keys, count", [(["platoon.speed", "controller.k_lp"], 2),
                                         (["platoon.speed"], 2), ([], 2)])
def test_plot_of_a_sweep_folder_writes_one_figure_per_output(tmp_path, keys, count):
    from latcosim.studies.sweep_plots import plot_sweep

    written = plot_sweep(synthetic_sweep(tmp_path, keys))
    assert [p.name for p in written] == ["verdict_e_lat.png", "verdict_e.png"][:count]
    assert all(p.parent == tmp_path / "figures" and p.stat().st_size > 5_000 for p in written)


@pytest.mark.parametrize("table, needle", [("a,b\n", "no point has results"),
                                           ("a,b\n1,2\n", "cannot read")])
def test_plot_of_a_broken_sweep_folder_is_one_line(tmp_path, capsys, table, needle):
    from latcosim.cli import main

    (tmp_path / "sweep_summary.csv").write_text(table)
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
