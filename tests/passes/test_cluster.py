"""--executor ray on an existing multi-node cluster (ray.cluster_utils.Cluster: a head and a second node,
each its own raylet, on this machine): output byte-identical to --executor local, also when a worker
process is killed in the middle of an episode (Ray runs the task again)."""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from dataengine.synth import SynthConfig, tree_digest, write_synthetic

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def cluster():
    import os
    import tempfile

    from ray.cluster_utils import Cluster

    if len(tempfile.gettempdir()) > 37 and not os.environ.get("RAY_TMPDIR"):  # sockets must fit 107 bytes
        os.environ["RAY_TMPDIR"] = "/tmp"
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    c.add_node(num_cpus=1)
    yield c
    c.shutdown()


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    d = tmp_path_factory.mktemp("cluster") / "src"
    write_synthetic(d, SynthConfig(fmt="hdf5", episodes=6, seed=2, duration_s=6.0, width=64, height=48))
    return d


@pytest.fixture(scope="module")
def local(source, tmp_path_factory):
    out = tmp_path_factory.mktemp("cluster") / "local"
    r = _cli("convert", str(source / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out


def _env():
    env = dict(os.environ)
    env.pop("RAY_ADDRESS", None)
    return env


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True, env=_env()
    )


def test_convert_on_a_two_node_cluster_equals_local(cluster, source, local, tmp_path):
    out = tmp_path / "ray"
    args = ["--executor", "ray", "--ray-address", cluster.address, "--workers", "2"]
    r = _cli("convert", str(source / "contract.yaml"), "-o", str(out), *args)
    assert r.returncode == 0, r.stderr
    assert tree_digest(out) == tree_digest(local)
    assert not list(out.glob(".probe-*"))  # each node's probe file was seen by the driver and removed


def test_a_killed_worker_is_retried_and_the_output_is_unchanged(cluster, source, local, tmp_path):
    import psutil

    out = tmp_path / "killed"
    args = ["--executor", "ray", "--ray-address", cluster.address, "--workers", "2"]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(source / "contract.yaml"),
            "-o",
            str(out),
            *args,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    killed = None
    deadline = time.time() + 120
    while killed is None and proc.poll() is None and time.time() < deadline:
        for p in psutil.process_iter(["pid", "cmdline"]):
            cmd = " ".join(p.info["cmdline"] or [])
            if cmd.startswith("ray::stage_episode"):  # a worker while it runs an episode's task
                os.kill(p.info["pid"], signal.SIGKILL)
                killed = p.info["pid"]
                break
        time.sleep(0.05)
    _, err = proc.communicate(timeout=300)
    assert killed is not None, "no worker was seen running an episode"
    assert proc.returncode == 0, err
    assert tree_digest(out) == tree_digest(local)


def test_an_unreachable_cluster_is_one_line(source, tmp_path):
    r = _cli(
        "plan",
        str(source / "contract.yaml"),
        "-o",
        str(tmp_path / "o"),
        "--executor",
        "ray",
        "--ray-address",
        "127.0.0.1:1",
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "cannot start or connect to the Ray cluster at 127.0.0.1:1" in r.stderr


def test_corpus_build_on_the_cluster_equals_local(cluster, source, local, tmp_path):
    """A one-profile corpus built with executor ray on the cluster: the profile's dataset has the bytes of
    the local conversion."""
    f = tmp_path / "corpus.yaml"
    f.write_text(
        f"name: c\noutput: out\nprofiles:\n  - contract: {source / 'contract.yaml'}\n"
        f"mixture: {{cap: 1.0}}\nexecutor: {{kind: ray, ray_address: '{cluster.address}', workers: 2}}\n"
    )
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 0, r.stdout + r.stderr
    (profile,) = [d for d in (tmp_path / "out").iterdir() if (d / "meta").is_dir()]
    # the same bytes, but for the dataset card: corpus build adds the validator's verdict to it
    card, local_card = (profile / "README.md").read_text(), (local / "README.md").read_text()
    assert card.startswith(local_card) and "## Validation" in card[len(local_card) :]
    copy = tmp_path / "profile"
    shutil.copytree(profile, copy)
    (copy / "README.md").write_text(local_card)
    assert tree_digest(copy) == tree_digest(local)


def test_a_node_that_cannot_see_the_output_is_refused_before_any_work(cluster, tmp_path, monkeypatch):
    """Simulated nodes with their own disks: the probe task writes where the driver cannot see it, or
    cannot write at all. Both refuse in one line naming the output and the node."""
    import dataengine.base.executors as ex
    from dataengine.base.errors import EngineError

    monkeypatch.setenv("RAY_ADDRESS", cluster.address)
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = str(tmp_path / "node-local-disk")

    def probe_on_own_disk(root, name):  # nested: Ray ships it by value to the worker
        import pathlib
        import socket

        p = pathlib.Path(elsewhere)
        p.mkdir(exist_ok=True)
        (p / name).write_text("x")
        return socket.gethostname()

    def probe_read_only(root, name):
        raise PermissionError(13, "Permission denied", f"{root}/{name}")

    try:
        ex.check_shared_output(out, "ray", 2)  # the real probe: both nodes see it
        assert not list(out.iterdir())
        monkeypatch.setattr(ex, "_probe", probe_on_own_disk)
        with pytest.raises(EngineError) as e:
            ex.check_shared_output(out, "ray", 2)
        msg = str(e.value)
        assert (
            "\n" not in msg and str(out) in msg and "is not visible here" in msg and "shared storage" in msg
        )
        monkeypatch.setattr(ex, "_probe", probe_read_only)
        with pytest.raises(EngineError) as e:
            ex.check_shared_output(out, "ray", 2)
        msg = str(e.value)
        assert "\n" not in msg and "cannot write the output directory" in msg and "Permission denied" in msg
    finally:
        ray.shutdown()


def test_a_corpus_builds_its_profiles_at_once_on_the_cluster_as_locally(cluster, source, tmp_path):
    """Two profiles at once on one shared Ray connection (executors.shared): the datasets and the corpus
    manifest equal those of the same corpus built on the local pool."""
    import pyarrow.parquet as pq

    second = source / "second.yaml"
    second.write_text((source / "contract.yaml").read_text().replace("name: synth_hdf5", "name: synth_b", 1))
    outs = {}
    for kind, executor in (
        ("local", "{kind: local, workers: 2}"),
        ("ray", f"{{kind: ray, ray_address: '{cluster.address}', workers: 2}}"),
    ):
        f = source / f"corpus_{kind}.yaml"
        out = tmp_path / kind
        f.write_text(
            f"name: two\noutput: {out}\nprofiles:\n  - contract: contract.yaml\n  - contract: second.yaml\n"
            f"mixture: {{cap: 0.6}}\nexecutor: {executor}\n"
        )
        r = _cli("corpus", "build", str(f))
        assert r.returncode == 0, r.stdout + r.stderr
        outs[kind] = out
    for name in ("synth_hdf5", "synth_b"):
        assert tree_digest(outs["ray"] / name) == tree_digest(outs["local"] / name)
    a, b = (pq.read_table(d / "manifest.parquet").drop(["dataset"]) for d in outs.values())
    assert a.equals(b)
