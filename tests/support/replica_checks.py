"""What the replica tests share (tests/synth/test_replicas*.py): the CLI in a subprocess, a replica written
and converted once per module, the manifest's findings, contracts edited as documents, and every slot of
every retained episode held against the replica's truth."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from dataengine.core.layout import canonical_layout
from dataengine.synth.replicas import write_replica

LAY = canonical_layout()
EPISODES = 4
# seconds per episode: DROID's idle first second trimmed, it still beats min_length_steps
SECONDS = {
    "abc130k": 6.0,
    "droid": 10.0,
    "droid_rlds": 10.0,
    "robocoin_realman": 6.0,
    "interndata_franka": 6.0,
    "galaxea": 8.0,
}
DUAL = ("genie1", "lift2", "split_aloha")  # InternData-A1's simulated two-arm robots
SECONDS.update({f"interndata_{r}": 6.0 for r in DUAL}, behavior_2026=6.0, hiw500=6.0)
# the later replicas are shorter: every second is CPU in `make test`
SECONDS.update({k: 4.0 for k in ("agibot_2026", "realsource", "agibot_beta", "robocoin_split_aloha")})
SECONDS["robocoin_split_aloha_50fps"] = 4.0
SECONDS.update({k: 4.0 for k in ("interndata_real_genie1", "behavior_2025", "hy_embodied")})
SECONDS["abc130k_mcap"] = SECONDS["abc130k"]  # the port's episodes, for the raw-against-port check


def cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


def convert(contract: Path, out: Path) -> list[dict]:
    r = cli("convert", str(contract), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    return pq.read_table(out / "meta/manifest.parquet").to_pylist()


def plan_rows(contract: Path, out: Path) -> list[dict]:
    from dataengine.passes.plan import plan

    plan(contract, out, workers=1)
    return pq.read_table(out / "meta/manifest.parquet").to_pylist()


def converted(tmp_path_factory, name: str, episodes: int, seed: int):
    """Replica `name` written and converted by its own contract: (source, output, manifest rows, truth)."""
    tmp = tmp_path_factory.mktemp(name)
    write_replica(tmp / "src", name, episodes, seed=seed, duration_s=SECONDS[name])
    rows = convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def codes(row: dict) -> set[str]:
    return {f["code"] for f in json.loads(row["findings"])}


def findings(row: dict, code: str) -> list[dict]:
    return [f for f in json.loads(row["findings"]) if f["code"] == code]


def yaml_edited(src: Path, tmp_path: Path, edit, sources: str) -> Path:
    """The replica's contract edited as a document (`edit(doc)`), reading `src/sources` from anywhere."""
    import yaml

    doc = yaml.safe_load((src / "contract.yaml").read_text())
    doc["source"]["files"] = [str(src / sources)]
    if doc["source"]["robot"].get("urdf"):
        doc["source"]["robot"]["urdf"] = str(src / "robot.urdf")
    edit(doc)
    p = tmp_path / "edited.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def names_to_indices(dataset: Path):
    """An edit that turns every selection by name into the positions those names have in `dataset`."""
    from adapters.lerobot import feature_names

    info = json.loads((dataset / "meta/info.json").read_text())
    at = {
        s: {n: k for k, n in enumerate(feature_names(info["features"][s]))}
        for s in ("observation.state", "action")
    }

    def by_index(node, stream=None):
        if isinstance(node, dict):
            stream = node.get("stream", stream)
            names = node.get("names")
            if isinstance(names, list) and stream in at and all(n in at[stream] for n in names):
                node["indices"] = [at[stream][n] for n in node.pop("names")]
            for v in node.values():
                by_index(v, stream)
        elif isinstance(node, list):
            for v in node:
                by_index(v, stream)

    return by_index


def assert_all_truth(out: Path, rows: list[dict], truth: dict, atol: float = 1e-5) -> None:
    """Every slot of the truth (`action:<slot>` in the action) of each source episode's retained frames
    against what was written; `rows` are the manifest's, in source order (rejected ones are skipped)."""
    import ondisk

    for e, row in enumerate(rows):
        if row["status"] != "retained":
            continue
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=atol, err_msg=f"episode {e} {slot}")
