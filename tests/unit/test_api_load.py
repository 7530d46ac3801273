"""latcosim.load on damaged or incomplete folders: one line naming the file (issue 11.6)."""

import json

import pytest

import latcosim
from latcosim.exceptions import LatcosimError

SUMMARY = "vehicle,index,l2_e_lat,l2_e,ratio_e_lat,ratio_e\nv1,1,1.5,2.0,,\nv2,2,0.75,1.0,0.5,0.5\n"


def folder(tmp_path, meta="{}", summary=SUMMARY):
    (tmp_path / "meta.json").write_text(meta)
    (tmp_path / "summary.csv").write_text(summary)
    return tmp_path


def one_line(exc):
    text = str(exc.value)
    assert "\n" not in text and "Traceback" not in text
    return text


def test_load_reads_a_sound_folder(tmp_path):
    run = latcosim.load(folder(tmp_path, meta=json.dumps({"complete": True})))
    assert run.meta["complete"] is True
    assert list(run.summary["l2_e_lat"]) == [1.5, 0.75]


@pytest.mark.parametrize("meta, needle", [("{not json", "not valid JSON"),
                                          ("[1, 2]", "JSON list"),
                                          ("", "not valid JSON")])
def test_load_names_a_damaged_meta_json(tmp_path, meta, needle):
    with pytest.raises(LatcosimError) as exc:
        latcosim.load(folder(tmp_path, meta=meta))
    text = one_line(exc)
    assert "meta.json" in text and needle in text


def test_load_of_a_missing_folder_or_a_file(tmp_path):
    with pytest.raises(LatcosimError) as exc:
        latcosim.load(tmp_path / "nowhere")
    assert "not found" in one_line(exc)
    (tmp_path / "file").write_text("x")
    with pytest.raises(LatcosimError) as exc:
        latcosim.load(tmp_path / "file")
    assert "is a file" in one_line(exc)


@pytest.mark.parametrize("summary, needle", [
    ("", "empty"),
    ("vehicle,index,norm\nv1,1,1.0\n", "lacks the column"),
    ("vehicle,index,l2_e_lat,l2_e,ratio_e_lat,ratio_e\nv1,1,abc,2.0,,\n", "not numbers"),
])
def test_load_names_a_damaged_table(tmp_path, summary, needle):
    run = latcosim.load(folder(tmp_path, summary=summary))
    with pytest.raises(LatcosimError) as exc:
        run.summary  # noqa: B018 (the property reads the file)
    text = one_line(exc)
    assert "summary.csv" in text and needle in text


def test_a_header_only_table_of_an_incomplete_run_reads_as_empty(tmp_path):
    run = latcosim.load(folder(tmp_path, summary=SUMMARY.splitlines()[0] + "\n"))
    assert run.summary.empty and "l2_e_lat" in run.summary.columns


def test_an_empty_parquet_table_keeps_its_header(tmp_path):
    import pandas as pd

    from latcosim.results.exports import write_parquet

    write_parquet(iter([]), tmp_path / "trajectory.parquet", header=["t", "vehicle", "index"])
    table = pd.read_parquet(tmp_path / "trajectory.parquet")
    assert table.empty and list(table.columns) == ["t", "vehicle", "index"]


def test_the_api_functions_stay_functions_after_every_module_is_imported():
    """A submodule named like an API function would replace it on the package once imported
    (``latcosim.sweep`` became the sweep module when another test imported it)."""
    import importlib
    import pkgutil

    for module in pkgutil.walk_packages(latcosim.__path__, "latcosim."):
        importlib.import_module(module.name)
    for name in latcosim.__all__:
        assert callable(getattr(latcosim, name)) and not isinstance(getattr(latcosim, name),
                                                                     type(latcosim)), name
