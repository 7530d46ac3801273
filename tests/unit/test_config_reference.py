"""The generated config reference (docs/config.md) is current and complete, and the CLI's
``config`` command and help texts say what they should."""

from __future__ import annotations

import dataclasses
import typing

import pytest
import tomllib

from latcosim import cli
from latcosim.config import reference as config_reference
from latcosim.config.run_config import Config, load
from latcosim.exceptions import ConfigError


def test_config_reference_is_up_to_date():
    current = config_reference.DOCUMENT.read_text() if config_reference.DOCUMENT.is_file() else ""
    assert current == config_reference.render(), (
        f"{config_reference.DOCUMENT} is out of date with the config dataclasses: run "
        f"`{config_reference.REGENERATE}` and commit the result")


def _all_keys(cls, prefix):
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        yield f"{prefix}.{f.name}"
        hint = hints[f.name]
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        while args and typing.get_origin(args[0]) is tuple:
            args = list(typing.get_args(args[0]))
        if args and dataclasses.is_dataclass(args[0]):
            yield from _all_keys(args[0], f"{prefix}.{f.name}[]")


def test_every_key_is_documented_with_meaning():
    rows = {row["key"]: row for _, _, table in config_reference.sections() for row in table}
    hints = typing.get_type_hints(Config)
    expected = set()
    for f in dataclasses.fields(Config):
        hint = hints[f.name]
        cls = hint if dataclasses.is_dataclass(hint) else typing.get_args(hint)[0]
        expected |= set(_all_keys(cls, f.name))
    assert set(rows) == expected
    undocumented = [k for k, row in rows.items() if row["meaning"] == "(undocumented)"]
    assert not undocumented, f"add these keys to their dataclass's Attributes: {undocumented}"


def test_probed_ranges_match_the_checks():
    rows = {row["key"]: row for _, _, table in config_reference.sections() for row in table}
    assert rows["simulation.sigma"]["range"] == "[0, 1]"
    assert rows["v2v.loss"]["range"] == "[0, 1)"
    assert rows["platoon.speed"]["range"] == "> 0" or rows["platoon.speed"]["range"].startswith(
        "(0, ")                                                             # positive
    assert rows["platoon.speed"]["unit"] == "m/s"
    assert rows["platoon.speed"]["default"] == "`10`"
    assert '`"lfp"`' in rows["controller.strategy"]["range"]
    tables = {f.name for f in dataclasses.fields(Config)
              if dataclasses.is_dataclass(typing.get_type_hints(Config)[f.name])}
    probed = 0
    for key, row in rows.items():                 # a closed bound at 0: 0 passes, -1e-9 not
        section, name = key.rsplit(".", 1)
        if row["range"].startswith(("[0, ", ">= 0")) and section in tables:
            load({section: {name: 0.0}}, ".", require_road=False)
            with pytest.raises(ConfigError):
                load({section: {name: -1e-9}}, ".", require_road=False)
            probed += 1
    assert probed >= 5


def test_config_command_prints_the_resolved_config(capsys, tmp_path):
    assert cli.main(["config", "--set", "platoon.vehicles=8",
                     "--set", "controller.k_lp=[-0.05]"]) == 0
    data = tomllib.loads(capsys.readouterr().out)
    assert data["platoon"]["vehicles"] == 8 and data["controller"]["k_lp"] == [-0.05]
    assert data["simulation"]["step"] == 0.01                            # defaults included
    assert cli.main(["config", "--set", "platoon.speeed=3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "platoon.speeed" in err


def test_help_explains_every_command(capsys):
    parser = cli._parser()
    commands = parser._subparsers._group_actions[0].choices
    for name, sub in commands.items():
        assert sub.description and len(sub.description) > 60, name
    text = commands["bench"].format_help()
    from latcosim.studies.bench import cases

    for case in cases():
        assert case.name in text
    assert "png" in commands["plot"].format_help() and "svg" in commands["plot"].format_help()
