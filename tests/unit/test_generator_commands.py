"""The two generator commands of the docs (``python -m latcosim.config.reference`` and
``python -m latcosim.results.contract``): options are options, never file names, and a
README without the generated table is one line and exit 2."""

from __future__ import annotations

import pytest

from latcosim.config import reference
from latcosim.results import contract


def test_reference_help_prints_usage_and_writes_no_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        reference.main(["--help"])
    assert exit_.value.code == 0
    assert "usage:" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_reference_writes_the_file_it_is_given(tmp_path):
    target = tmp_path / "config.md"
    assert reference.main([str(target)]) == 0
    assert target.read_text() == reference.render()


def test_contract_on_a_readme_without_the_table_is_one_line_and_exit_2(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# a README without the generated table\n")
    assert contract.main([str(readme)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "markers" in err
    assert readme.read_text() == "# a README without the generated table\n"
    assert contract.main([str(tmp_path / "missing.md")]) == 2


def test_contract_updates_a_readme_with_the_table(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{contract.START}\nSTALE TABLE\n{contract.END}\nafter\n")
    assert contract.main([str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("before\n") and text.endswith("\nafter\n")
    assert contract.markdown() in text and "STALE TABLE" not in text
    assert contract.main([str(readme)]) == 0
    assert "already up to date" in capsys.readouterr().out
