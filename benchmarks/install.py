"""Install size and time of the core against [loader] and [all], each in a fresh venv at the lock's
versions (torch from TORCH_SPEC first where an extra needs it, as the Makefile does). Wheels come from
pip's cache when it has them, so the times are of installing, not of downloading.

Usage: python benchmarks/install.py [--extras core,loader,all]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
TORCH_SPEC = os.environ.get("TORCH_SPEC", "torch==2.13.0")


def size_mib(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink()) / 2**20


def run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)  # pip's index warnings stay out of the table
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr[-2000:]}")


def install(venv: Path, extra: str) -> float:
    run([sys.executable, "-m", "venv", str(venv)])
    pip = [str(venv / "bin" / "pip"), "install", "-q"]
    t = time.perf_counter()
    if extra != "core":
        run([*pip, TORCH_SPEC])
    target = str(REPO) if extra == "core" else f"{REPO}[{extra}]"
    run([*pip, "-c", str(REPO / "requirements.lock"), "-e", target])
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--extras", default="core,loader,all")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for extra in a.extras.split(","):
            venv = Path(tmp) / extra
            wall = install(venv, extra)
            site = next((venv / "lib").glob("python3*/site-packages"))
            n = len(list(site.glob("*.dist-info")))
            rows.append((extra, wall, size_mib(site), n))
    base = rows[0]
    print("install     | time s | site-packages MiB | distributions")
    for extra, wall, mib, n in rows:
        print(f"{extra:11s} | {wall:6.1f} | {mib:8.0f} ({mib / base[2]:.1f}x) | {n}")


if __name__ == "__main__":
    main()
