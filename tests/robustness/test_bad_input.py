"""Damaged or mismatched inputs to the commands after conversion: one line naming the file, exit 2, no
traceback, and nothing created for a call that fails."""

import json
import shutil
import subprocess
import sys

import pytest


def _cli(*args, module="dataengine.cli"):
    r = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr


def _one_line_error(rc, err, *needles):
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for n in needles:
        assert n in err, err


@pytest.fixture
def damaged(synth_dataset, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(synth_dataset, d)
    return d


def test_truncated_parquet_is_named_by_view_report_and_sample(damaged, tmp_path):
    pytest.importorskip("rerun")  # the command's extra
    pytest.importorskip("matplotlib")  # the command's extra
    f = damaged / "data" / "chunk-000" / "file-000.parquet"  # every episode's rows: the file is packed
    f.write_bytes(f.read_bytes()[:300])
    rc, _, err = _cli("view", str(damaged), "--episode", "1", "--save", str(tmp_path / "v.rrd"))
    _one_line_error(rc, err, "file-000.parquet: unreadable parquet")
    rc, _, err = _cli("report", str(damaged), "-o", str(tmp_path / "r"))
    _one_line_error(rc, err, "file-000.parquet: unreadable parquet")
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_truncated_video_is_named_by_view_and_sample(damaged, tmp_path):
    pytest.importorskip("rerun")  # the command's extra
    pytest.importorskip("matplotlib")  # the command's extra
    for f in (damaged / "videos" / "observation.images.primary" / "chunk-000").glob("*.mp4"):
        f.write_bytes(f.read_bytes()[: f.stat().st_size // 3])  # every episode's: any sample meets one
    rc, _, err = _cli("view", str(damaged), "--save", str(tmp_path / "v.rrd"))
    _one_line_error(rc, err, "file-000.mp4: unreadable video")
    rc, _, err = _cli("sample", str(damaged), "--n", "2", "--save", str(tmp_path / "s.png"))
    _one_line_error(rc, err, ".mp4: cannot decode frames")


@pytest.mark.slow
def test_report_refuses_a_validation_or_mixture_of_other_datasets(synth_dataset, tmp_path):
    pytest.importorskip("matplotlib")  # the command's extra
    other = tmp_path / "other"
    shutil.copytree(synth_dataset, other)
    val = tmp_path / "val.json"
    assert _cli(str(other), "--json", str(val), module="validator.cli")[0] == 0
    rc, _, err = _cli("report", str(synth_dataset), "-o", str(tmp_path / "r"), "--validation", str(val))
    _one_line_error(rc, err, "val.json: is not about", str(synth_dataset))
    mix = tmp_path / "mix.json"
    assert _cli("mix", str(other), "--cap", "1", "-o", str(mix))[0] == 0, "mix"
    rc, _, err = _cli("report", str(synth_dataset), "-o", str(tmp_path / "r"), "--mixture", str(mix))
    _one_line_error(rc, err, "mix.json: is not about")
    assert not (tmp_path / "r").exists()
    # about the right datasets, both are accepted
    assert (
        _cli(
            "report", str(other), "-o", str(tmp_path / "ok"), "--validation", str(val), "--mixture", str(mix)
        )[0]
        == 0
    )


def test_mix_refuses_unreadable_statistics(damaged, tmp_path):
    (damaged / "meta" / "normalization.json").write_text('{"features": {}}')
    rc, _, err = _cli("mix", str(damaged), "--cap", "1", "-o", str(tmp_path / "m.json"))
    _one_line_error(rc, err, "normalization.json is unreadable", "dataengine stats")
    assert not (tmp_path / "m.json").exists()


def test_validator_report_paths_are_created_and_usage_errors_exit_2(synth_dataset, tmp_path):
    out = tmp_path / "new" / "dir" / "report.json"
    rc, _, err = _cli(str(synth_dataset), "--json", str(out), module="validator.cli")
    assert rc == 0, err
    assert json.loads(out.read_text())["datasets"] == [str(synth_dataset.resolve())]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, _, err = _cli(str(synth_dataset), "--junit", str(blocker / "j.xml"), module="validator.cli")
    _one_line_error(rc, err, "j.xml: cannot write the report")


def test_a_parquet_read_names_a_missing_column_instead_of_dropping_it(tmp_path):
    # dataengine reads parquet through ParquetFile (pq.read_table imports pyarrow.dataset), which on its
    # own would return a table without a requested column that the file lacks
    import pyarrow as pa
    import pyarrow.parquet as pq

    from dataengine.base.errors import EngineError
    from dataengine.base.tables import read_table

    path = tmp_path / "rows.parquet"
    pq.write_table(pa.table({"status": ["retained"], "reason": [None]}), path)
    assert read_table(path, ["status"]).column_names == ["status"]
    with pytest.raises(EngineError, match=r"rows\.parquet: unreadable parquet .*no column 'episode_uid'"):
        read_table(path, ["status", "episode_uid"])
    with pytest.raises(EngineError, match=r"missing"):
        read_table(tmp_path / "absent.parquet")
