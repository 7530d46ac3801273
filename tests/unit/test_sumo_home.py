"""`sumo:` paths resolve to the installed SUMO's tools even when SUMO_HOME points elsewhere."""

from pathlib import Path

from latcosim.config.run_config import resolve_path, sumo_home


def test_sumo_home_skips_a_folder_without_tools(tmp_path, monkeypatch):
    # import libsumo sets SUMO_HOME to the sumo_data package, which has SUMO's data only
    (tmp_path / "data").mkdir()
    monkeypatch.setenv("SUMO_HOME", str(tmp_path))
    home = sumo_home()
    assert home != tmp_path
    assert (home / "tools" / "game" / "racing" / "spreewaldring.net.xml").is_file()
    net = resolve_path("sumo:tools/game/racing/spreewaldring.net.xml", Path("."))
    assert Path(net).is_file()


def test_sumo_home_keeps_a_users_sumo_home_with_tools(tmp_path, monkeypatch):
    (tmp_path / "tools").mkdir()
    monkeypatch.setenv("SUMO_HOME", str(tmp_path))
    assert sumo_home() == tmp_path
