"""--level meta | data | full: each level reads what it says (meta: no row value and no frame; data: no
frame), catches every planted defect its checks can see, passes the ones only a deeper level can see,
and reports what it left out as skipped, never as passed."""

import json
import shutil
import subprocess
import sys

import pytest
from mutants import MUTANTS

from validator import episode, generic_episode
from validator.catalog import depths_of
from validator.core import validate

pytestmark = pytest.mark.slow  # a converted dataset per case: make test-fast leaves it out

BY_NAME = {m.name: m for m in MUTANTS}
# the shallowest level whose checks see the defect
SEEN_FROM = {
    "wrong total_frames": "meta",
    "sha256 mismatch": "meta",
    "episode on disk missing from the manifest": "meta",
    "info.json: a stream copy with encoder settings": "meta",
    "packed: from_timestamp off by one frame": "meta",
    "missing meta file": "meta",
    "corrupt parquet footer": "meta",
    "truncated video": "meta",
    "nan in an unmasked slot": "data",
    "timestamp drift": "data",
    "stale stats.json": "data",
    "views of one episode swapped": "full",
}
LEVELS = ("meta", "data", "full")


def _refuse(what: str):
    def refuse(*args, **kwargs):
        raise AssertionError(f"{what} read below its level")

    return refuse


@pytest.fixture
def shallow(monkeypatch):
    """Make reading rows or decoding frames fail: a level that does either is caught."""

    def at(level: str) -> None:
        if level == "meta":
            monkeypatch.setattr(episode, "episode_rows", _refuse("rows"))
            monkeypatch.setattr(generic_episode, "episode_rows", _refuse("rows"))
        if level in ("meta", "data"):
            monkeypatch.setattr(episode, "check_video", _refuse("frames"))
            monkeypatch.setattr(generic_episode, "check_video", _refuse("frames"))

    return at


@pytest.mark.parametrize("name", sorted(SEEN_FROM))
def test_each_level_catches_what_its_checks_can_see_and_no_more(synth_dataset, tmp_path, name):
    m = BY_NAME[name]
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    m.plant(ds)
    for level in LEVELS:
        rep = validate([ds], workers=1, level=level)
        failed = set(rep.failed_checks())
        seen = LEVELS.index(level) >= LEVELS.index(SEEN_FROM[name])
        if seen:
            assert m.expect in failed, (level, [f.line() for f in rep.failures])
            assert failed <= {m.expect, *m.also}, (level, [f.line() for f in rep.failures])
        else:
            assert rep.ok, (level, [f.line() for f in rep.failures])
            assert level in rep.tallies[m.expect].skipped or rep.tallies[m.expect].checked, level


@pytest.mark.parametrize("level", ["meta", "data"])
def test_a_level_reads_nothing_deeper_and_says_what_it_left_out(synth_dataset, shallow, level):
    shallow(level)
    rep = validate([synth_dataset], workers=1, level=level)
    assert rep.ok, [f.line() for f in rep.failures]
    deeper = [c for c, t in rep.tallies.items() if t.skipped.startswith(f"--level {level}")]
    assert "video.content" in deeper and "video.black" in deeper, deeper
    if level == "meta":
        assert {"values.finite", "rot.orthonormal"} <= set(deeper), deeper
        assert rep.tallies["schema.counts"].checked and rep.tallies["manifest.sha256"].checked
        assert rep.tallies["stats.match"].checked  # stats.json's shapes; its values are --level data's
        assert any("--level meta" in n and "schema.counts" in n for n in rep.notes), rep.notes
    else:
        assert rep.tallies["values.finite"].checked and rep.tallies["stats.match"].checked
    for code in deeper:  # only checks with a part that reads deeper than the level
        assert any(LEVELS.index(d) > LEVELS.index(level) for d in depths_of(code)), code
    ran = [c for c, t in rep.tallies.items() if t.checked]
    for code in ran:  # and nothing ran that only a deeper level may run
        assert any(LEVELS.index(d) <= LEVELS.index(level) for d in depths_of(code)), code


def test_a_foreign_dataset_at_meta_reads_no_row_and_no_frame(shared_data, shallow):
    shallow("meta")
    rep = validate([shared_data / "lerobot" / "so101_v30"], workers=1, level="meta")
    assert rep.ok, [f.line() for f in rep.failures]
    assert rep.tallies["video.frames"].checked and rep.tallies["schema.counts"].checked
    assert rep.tallies["values.finite"].skipped.startswith("--level meta"), rep.tallies["values.finite"]


@pytest.mark.parametrize("level", LEVELS)
def test_a_stats_json_of_the_wrong_shape_fails_at_every_level(synth_dataset, tmp_path, level):
    """meta checks stats.json's shapes against info.json's features (data and full compare the values,
    shapes included): a statistic of 79 channels for an 80-D feature is caught without reading a row."""
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    path = ds / "meta" / "stats.json"
    stats = json.loads(path.read_text())
    stats["action"]["q50"] = stats["action"]["q50"][:-1]
    path.write_text(json.dumps(stats))
    rep = validate([ds], workers=1, level=level)
    assert rep.failed_checks() == ["stats.match"], [f.line() for f in rep.failures]
    assert any("action.q50" in f.where for f in rep.failures), [f.line() for f in rep.failures]


def test_level_errors_are_one_line(synth_dataset, tmp_path):
    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "validator.cli", str(synth_dataset), *args], capture_output=True, text=True
        )

    bad = cli("--level", "quick")
    assert bad.returncode == 2 and "--level quick: choose one of meta, data, full" in bad.stderr, bad.stderr
    shard = cli("--level", "meta", "--shard", "0/2", "--json", str(tmp_path / "p.json"))
    assert shard.returncode == 2 and "--level meta does not read" in shard.stderr, shard.stderr
    ok = cli("--level", "meta")
    assert ok.returncode == 0 and "skipped" in ok.stdout, ok.stdout[-2000:]
