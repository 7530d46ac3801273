"""Tests of latcosim.config.run_config: typed loading, validation, overrides, paths and round
trip."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import tomli_w

from latcosim.config.run_config import (
    Config,
    PlatoonConfig,
    RoadConfig,
    apply_overrides,
    build,
    load,
    load_file,
    parse_override,
    to_dict,
)
from latcosim.controllers.gains import ControllerGains
from latcosim.exceptions import ConfigError, LatcosimError
from latcosim.road.network import LaneChange

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def minimal(**sections) -> dict:
    """Raw config data with the two required keys, plus extra sections."""
    data = {"road": {"net": "net.net.xml", "route": ["a", "b"]}}
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return data


def test_minimal_config_gets_the_documented_defaults(tmp_path):
    config = load(minimal(), tmp_path)
    assert config.road.net == str((tmp_path / "net.net.xml").resolve())
    assert config.road.route == ("a", "b")
    assert config.platoon == PlatoonConfig()
    assert (config.platoon.vehicles, config.platoon.speed) == (6, 10.0)
    assert config.controller == ControllerGains()
    assert config.vehicle.mass == 1896.0
    assert config.simulation.step == 0.01
    assert config.output.grid_spacing == 0.1


def test_default_output_directory_is_resolved_like_a_given_one(tmp_path):
    defaulted = load(minimal(), tmp_path)
    given = load(minimal(output={"directory": "results/run"}), tmp_path)
    assert defaulted.output.directory == given.output.directory


def test_config_error_is_a_latcosim_error():
    assert issubclass(ConfigError, LatcosimError)


@pytest.mark.parametrize(("data", "key"), [
    ({"platoon": {"vehicle": 3}}, "platoon.vehicle"),
    ({"controller": {"kp": [0.1, 0.2]}}, "controller.kp"),
    ({"vehicle": {"mass_kg": 1500.0}}, "vehicle.mass_kg"),
    ({"simulations": {"step": 0.1}}, "simulations"),
])
def test_unknown_key_raises_naming_the_key(tmp_path, data, key):
    with pytest.raises(ConfigError, match=f"unknown config key '{key}'"):
        load({**minimal(), **data}, tmp_path)


def test_unknown_key_inside_a_lane_change_is_named(tmp_path):
    data = minimal(road={"lane_changes": [{"edge": "a", "pos": 1.0, "length": 5.0,
                                           "to_lane": 1, "profile": "cos"}]})
    with pytest.raises(ConfigError, match=r"road\.lane_changes\[0\]\.profile"):
        load(data, tmp_path)


@pytest.mark.parametrize(("section", "key", "value"), [
    ("platoon", "vehicles", "six"),
    ("platoon", "vehicles", 6.0),
    ("platoon", "vehicles", True),
    ("platoon", "speed", "fast"),
    ("platoon", "speed", True),
    ("controller", "k_p", 0.5),
    ("controller", "k_p", [0.06, "x"]),
    ("controller", "strategy", 1),
    ("simulation", "stop_off_road", 1),
    ("road", "route", "a b"),
    ("vehicle", "mass", [1.0]),
])
def test_wrong_type_raises_naming_the_key(tmp_path, section, key, value):
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        load(minimal(**{section: {key: value}}), tmp_path)


def test_section_that_is_not_a_table_raises(tmp_path):
    with pytest.raises(ConfigError, match="platoon must be a table"):
        load({**minimal(), "platoon": 5}, tmp_path)


def test_integers_are_accepted_for_floats(tmp_path):
    config = load(minimal(platoon={"speed": 12}, controller={"k_ff": 2}), tmp_path)
    assert config.platoon.speed == 12.0 and isinstance(config.platoon.speed, float)
    assert config.controller.k_ff == 2.0 and isinstance(config.controller.k_ff, float)


@pytest.mark.parametrize(("section", "key", "value"), [
    ("platoon", "vehicles", 0),
    ("platoon", "speed", -1.0),
    ("platoon", "speed", 0.0),
    ("platoon", "spacing", 0.0),
    ("platoon", "start", -5.0),
    ("simulation", "step", 0.0),
    ("simulation", "step", 2.0),
    ("simulation", "sigma", 1.5),
    ("simulation", "max_time", -1.0),
    ("output", "grid_spacing", 0.0),
    ("vehicle", "mass", -1896.0),
    ("vehicle", "cornering_rear", 0.0),
    ("controller", "output", "y"),
])
def test_out_of_range_raises(tmp_path, section, key, value):
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        load(minimal(**{section: {key: value}}), tmp_path)


def test_mismatched_lfp_gain_length_raises(tmp_path):
    with pytest.raises(ConfigError, match="k_lp"):
        load(minimal(controller={"output": "e"}), tmp_path)


@pytest.mark.parametrize(("data", "message"), [
    ({"road": {"route": ["a"]}}, "road.net is missing"),
    ({"road": {"net": "n.net.xml"}}, "road.route is missing"),
])
def test_required_keys(tmp_path, data, message):
    with pytest.raises(ConfigError, match=message):
        load(data, tmp_path)


@pytest.mark.parametrize(("text", "keys", "value"), [
    ("platoon.speed=12.5", ["platoon", "speed"], 12.5),
    ("platoon.vehicles=12", ["platoon", "vehicles"], 12),
    ("controller.k_lp=[-0.05]", ["controller", "k_lp"], [-0.05]),
    ("controller.k_p=[0.1, 1]", ["controller", "k_p"], [0.1, 1]),
    ('output.directory="out dir"', ["output", "directory"], "out dir"),
    ("controller.strategy=ff", ["controller", "strategy"], "ff"),
    ("road.net=nets/a.net.xml", ["road", "net"], "nets/a.net.xml"),
    ("simulation.stop_off_road=true", ["simulation", "stop_off_road"], True),
    ("road.route=['x', 'y']", ["road", "route"], ["x", "y"]),
    (" platoon.start = 3", ["platoon", "start"], 3),
    ("controller.k_ff=1e-1", ["controller", "k_ff"], 0.1),
    ("output.directory=a=b", ["output", "directory"], "a=b"),
])
def test_parse_override_values(text, keys, value):
    parsed_keys, parsed = parse_override(text)
    assert parsed_keys == keys
    assert parsed == value
    assert type(parsed) is type(value)


def test_parse_override_needs_an_equals_sign():
    with pytest.raises(ConfigError, match="section.key=value"):
        parse_override("platoon.speed")


def test_apply_overrides_copies_and_creates_sections(tmp_path):
    data = minimal(platoon={"speed": 10.0})
    out = apply_overrides(data, ["platoon.speed=15", "controller.strategy=ff",
                                 "controller.k_ff=1.5"])
    assert data["platoon"] == {"speed": 10.0}  # the input is untouched
    assert "controller" not in data
    assert out["platoon"]["speed"] == 15
    assert out["controller"] == {"strategy": "ff", "k_ff": 1.5}
    config = load(data, tmp_path, ["platoon.speed=15", "controller.strategy=ff"])
    assert config.platoon.speed == 15.0
    assert config.controller.strategy == "ff"


def test_override_into_a_value_that_is_not_a_section_raises():
    with pytest.raises(ConfigError, match="not a section"):
        apply_overrides({"platoon": {"speed": 10.0}}, ["platoon.speed.x=1"])


def test_override_with_a_bad_key_is_caught_by_build(tmp_path):
    with pytest.raises(ConfigError, match="unknown config key 'platoon.sped'"):
        load(minimal(), tmp_path, ["platoon.sped=12"])


def write(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(tomli_w.dumps(data).encode())
    return path


def test_relative_paths_resolve_against_the_config_file_directory(tmp_path, monkeypatch):
    config_file = write(tmp_path / "experiments" / "run.toml", {
        "road": {"net": "../nets/track.net.xml", "route": ["e1"]},
        "output": {"directory": "results/x"},
    })
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    config = load_file(Path("..") / "experiments" / "run.toml")
    assert config.road.net == str((tmp_path / "nets" / "track.net.xml").resolve())
    assert config.output.directory == str((tmp_path / "experiments" / "results/x").resolve())
    # Absolute paths stay as they are.
    absolute = str(tmp_path / "abs.net.xml")
    config = load_file(config_file, [f'road.net="{absolute}"'])
    assert config.road.net == absolute


def test_path_file_supplies_route_lane_and_lane_changes(tmp_path):
    write(tmp_path / "cfg" / "desired_path.toml", {
        "route": ["s", "t", "u"],
        "lane": 1,
        "lane_changes": [{"edge": "t", "pos": 30.0, "length": 55.0, "to_lane": 0},
                         {"edge": "u", "pos": 10, "length": 40.0, "to_lane": 1}],
    })
    config_file = write(tmp_path / "cfg" / "run.toml", {
        "road": {"net": "n.net.xml", "path_file": "desired_path.toml", "route": ["old"]},
    })
    config = load_file(config_file)
    assert config.road.path_file == str((tmp_path / "cfg" / "desired_path.toml").resolve())
    assert config.road.route == ("old",)  # a key the config gives wins
    assert config.road.lane == 1  # the others come from the path file
    assert config.road.lane_changes == (LaneChange("t", 30.0, 55.0, 0),
                                        LaneChange("u", 10.0, 40.0, 1))
    assert isinstance(config.road.lane_changes[1].pos, float)


def test_path_file_rejects_unknown_keys(tmp_path):
    write(tmp_path / "p.toml", {"route": ["a"], "speed": 3.0})
    write(tmp_path / "run.toml", {"road": {"net": "n.net.xml", "path_file": "p.toml"}})
    with pytest.raises(ConfigError, match="unknown key 'speed' in path file"):
        load_file(tmp_path / "run.toml")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_file(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[road\nnet = 1\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_file(bad)
    write(tmp_path / "run.toml", {"road": {"net": "n.net.xml", "path_file": "missing.toml"}})
    with pytest.raises(ConfigError, match="not found"):
        load_file(tmp_path / "run.toml")


@pytest.mark.parametrize("overrides", [
    [],
    ["controller.k_ff=1.59", "controller.strategy=ff", "platoon.vehicles=12"],
    ["controller.output=e", "controller.k_lp=[-0.04, 0.0]", "controller.k_ld=[-0.3, 0.1]",
     "simulation.stop_off_road=true", "vehicle.mass=1500"],
])
def test_to_dict_round_trips_through_toml(tmp_path, overrides):
    write(tmp_path / "p.toml", {"route": ["a", "b"], "lane": 1, "lane_changes": [
        {"edge": "b", "pos": 5.0, "length": 50.0, "to_lane": 0}]})
    write(tmp_path / "run.toml", {"road": {"net": "n.net.xml", "path_file": "p.toml"},
                                  "output": {"directory": "out"}})
    config = load_file(tmp_path / "run.toml", overrides)
    text = tomli_w.dumps(to_dict(config))
    again = load(tomllib.loads(text), tmp_path / "somewhere" / "else")
    assert again == config
    assert isinstance(again, Config)


def test_to_dict_round_trips_with_the_default_output_directory(tmp_path):
    write(tmp_path / "run.toml", {"road": {"net": "n.net.xml", "route": ["a"]}})
    config = load_file(tmp_path / "run.toml")
    again = load(tomllib.loads(tomli_w.dumps(to_dict(config))), tmp_path / "results")
    assert again == config


def test_to_dict_leaves_out_none_and_lists_tuples(tmp_path):
    config = load(minimal(), tmp_path)
    data = to_dict(config)
    assert "k_ff" not in data["controller"]  # None: computed from the speed
    assert data["controller"]["k_p"] == [0.06, 0.96]
    assert data["road"]["route"] == ["a", "b"]


def test_build_directly():
    road = build(RoadConfig, {"net": "x", "route": ["a"], "lane_changes": [
        {"edge": "a", "pos": 1, "length": 2, "to_lane": 1}]}, "road")
    assert road.lane_changes[0] == LaneChange("a", 1.0, 2.0, 1)
    with pytest.raises(ConfigError, match="unknown config key 'road.foo'"):
        build(RoadConfig, {"foo": 1}, "road")


def test_set_wins_over_the_path_file():
    """``road.path_file`` fills the road keys not given; ``--set`` (or the config) wins:
    the paper's path file has 4 lane changes per lap, ``--set road.lane_changes=[]`` none."""
    from latcosim.config.run_config import load_file

    paper = Path(__file__).resolve().parents[2] / "experiments" / "paper_lfp.toml"
    assert len(load_file(paper).road.lane_changes) == 4
    assert load_file(paper, ["road.lane_changes=[]"]).road.lane_changes == ()
    assert load_file(paper, ["road.lane=1"]).road.lane == 1
    assert load_file(paper).road.lane == 0
