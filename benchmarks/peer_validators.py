"""Our validator beside the community's LeRobot validators, on the same planted defects and on the real
third-party datasets. Run by `benchmarks/peer_validators.sh`, which builds the peers' venvs (never our
dependencies); not in CI.

Protocol. Every defect of the validator's mutation catalogue (`tests/mutants.py`, planted the way an engine
bug would plant it) goes into its own copy of a clean dataset: a converted synthetic source (3 views, packed
like LeRobot's defaults) and, with ../shared/data, the converted real G1 fixture (real camera video). The
generic catalogue (`tests/test_validate_lerobot.py`) is planted into a clean LeRobot v2.1 copy of the G1
subset. A peer catches a defect when it reports a failure (its top severity) that it does not report on
the clean copy: its noise on a clean dataset never counts for it. A new warning only is listed as `warn`.
Ours catches a defect when the check aimed at it fails.

    .venv/bin/python benchmarks/peer_validators.py --peer-bin build/peer-venv/bin --lint-bin build/lint-venv/bin
"""

from __future__ import annotations

import argparse
import functools
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))  # the defect catalogues are the tests' own

SHARED = REPO / ".." / "shared" / "data"
TOOLS = ("ours", "lerobot-doctor", "robovet", "physlint", "lerobot-lint")
# checks only a validator that reads our sidecars can make (manifest, contract, masks, 6-D layout, source
# time, the synthetic picture): a peer cannot be expected to catch these, and the totals say so
SIDECAR_CHECKS = (
    "manifest.",
    "contract.",
    "rot.",
    "values.masked_zero",
    "video.content",
    "time.source",
    "time.gap",
)


def needs_sidecars(expect: str) -> bool:
    return expect.startswith(SIDECAR_CHECKS)


def _run(cmd: list[str], timeout: int = 600) -> tuple[int, str]:
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired:
        return 124, "timeout"


def findings(tool: str, ds: Path, bins: dict[str, Path], tmp: Path) -> tuple[set, set, str]:
    """(failure keys, warning keys, a one-line verdict) of one tool on one dataset."""
    if tool == "ours":
        from validator.core import validate

        rep = validate([ds], workers=1)
        fails = {f.check for f in rep.failures} | set(rep.failed_checks())
        return (
            fails,
            {f.check for f in rep.warnings},
            "valid" if rep.ok else "invalid: " + ", ".join(sorted(fails)),
        )
    if tool == "lerobot-doctor":
        rc, out = _run([str(bins["peer"] / "lerobot-doctor"), "check", str(ds), "--json"])
        try:
            doc = json.loads(out[out.index("{") :])
        except ValueError:
            return {f"crash rc={rc}"}, set(), f"no report (rc {rc})"
        fails = {c["name"] for c in doc.get("checks", []) if c.get("severity") == "FAIL"}
        warns = {c["name"] for c in doc.get("checks", []) if c.get("severity") == "WARN"}
        return fails, warns, f"{doc.get('overall_severity')}: {len(fails)} failing checks"
    if tool == "robovet":
        report = tmp / "robovet.json"
        report.unlink(missing_ok=True)
        rc, _ = _run([str(bins["peer"] / "robovet"), "doctor", str(ds), "--json", str(report)])
        if not report.is_file():
            return {f"crash rc={rc}"}, set(), f"no report (rc {rc})"
        doc = json.loads(report.read_text())
        fails = {r["check_id"] for r in doc["results"] if r["severity"] == "FAIL"}
        warns = {r["check_id"] for r in doc["results"] if r["severity"] == "WARN"}
        return fails, warns, f"{doc.get('worst')}: {', '.join(sorted(fails)) or 'no FAIL'}"
    if tool == "physlint":
        rc, out = _run([str(bins["peer"] / "physlint"), "check", str(ds), "-f", "json"])
        try:
            doc = json.loads(out[out.index("{") :])
        except ValueError:
            return {f"crash rc={rc}"}, set(), f"no report (rc {rc})"
        fails = {r["rule_id"] for r in doc.get("results", []) if r.get("status") in ("failed", "errored")}
        return fails, set(), f"{doc.get('status')}: {', '.join(sorted(fails)) or 'no failed rule'}"
    if tool == "lerobot-lint":
        report = tmp / "lelint.json"
        report.unlink(missing_ok=True)
        rc, _ = _run([str(bins["lint"] / "lelint"), "check", str(ds), "--json", str(report)])
        if not report.is_file():
            return {f"crash rc={rc}"}, set(), f"no report (rc {rc})"
        doc = json.loads(report.read_text())
        keys = {
            sev: {
                (f["check"], f.get("episode"), f.get("joint"))
                for f in doc["findings"]
                if f["severity"] == sev
            }
            for sev in ("error", "warning")
        }
        s = doc.get("summary", {})
        return keys["error"], keys["warning"], f"{s.get('errors')} errors, {s.get('warnings')} warnings"
    raise ValueError(tool)


def _convert(contract: Path, out: Path) -> Path:
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "convert", str(contract), "-o", str(out), "--workers", "2"],
        capture_output=True,
        text=True,
    )
    if r.returncode:
        raise SystemExit(f"convert {contract}: {r.stderr.strip()}")
    return out


def _v21(edit, ds: Path) -> None:
    edit(ds, "v2.1")


def bases(work: Path) -> list[tuple[str, Path, set, list]]:
    """(name, clean dataset, what it has, [(defect, plant, expected check)])."""
    from mutants import MUTANTS
    from test_validate_lerobot import DEFECTS, _g1_v2

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(work / "src", SynthConfig(fmt="ros2-mcap", episodes=6, seed=3, defects=False))
    synth = _convert(work / "src" / "contract.yaml", work / "synthetic")
    out = [
        (
            "synthetic",
            synth,
            {"video", "rotation", "urdf", "gripper", "episodes2", "synthetic", "joints", "packed"},
            [(m.name, m.plant, m.expect, m.needs) for m in MUTANTS],
        )
    ]
    if SHARED.is_dir():
        g1 = _convert(REPO / "contracts/unitree_g1_inspire_v21.yaml", work / "g1")
        out.append(
            (
                "g1",
                g1,
                {"video", "episodes2", "packed", "joints"},
                [(m.name, m.plant, m.expect, m.needs) for m in MUTANTS],
            )
        )
        v21 = _g1_v2(SHARED.resolve(), work / "g1_v21", "v2.1")
        generic = [(n, functools.partial(_v21, e), c, ()) for n, vs, e, c in DEFECTS if "v2.1" in vs]
        out.append(("g1-v2.1 (foreign)", v21, set(), generic))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--peer-bin", type=Path, required=True, help="bin/ of the venv with doctor, robovet, physlint"
    )
    ap.add_argument("--lint-bin", type=Path, required=True, help="bin/ of the lerobot-lint venv")
    ap.add_argument("--out", type=Path, default=REPO / "build/peer_validators.json")
    ap.add_argument("--limit", type=int, default=None, help="at most N defects per base (a quick look)")
    args = ap.parse_args()
    bins = {"peer": args.peer_bin, "lint": args.lint_bin}
    rows, real = [], []
    started = time.time()
    with tempfile.TemporaryDirectory() as t:
        work = Path(t)
        for name, clean, has, defects in bases(work):
            base = {tool: findings(tool, clean, bins, work) for tool in TOOLS}
            print(f"== {name}: clean copy: " + "; ".join(f"{k}: {v[2]}" for k, v in base.items()), flush=True)
            for defect, plant, expect, needs in defects[: args.limit]:
                if not set(needs) <= has:
                    continue
                ds = work / "case"
                shutil.rmtree(ds, ignore_errors=True)
                shutil.copytree(clean, ds)
                try:
                    plant(ds)
                except BaseException as e:  # a defect this base cannot hold (the catalogue says pytest.skip)
                    if isinstance(e, KeyboardInterrupt):
                        raise
                    print(f"   skip {defect}: {type(e).__name__}: {e}")
                    continue
                row = {"base": name, "defect": defect, "expect": expect, "sidecar": needs_sidecars(expect)}
                for tool in TOOLS:
                    fails, warns, _ = findings(tool, ds, bins, work)
                    if tool == "ours":
                        row[tool] = "caught" if expect in fails else ("other" if fails else "-")
                    else:
                        new_f, new_w = fails - base[tool][0], warns - base[tool][1]
                        row[tool] = "caught" if new_f else ("warn" if new_w else "-")
                rows.append(row)
                print(f"   {defect:55s} " + " ".join(f"{row[tool]:7s}" for tool in TOOLS), flush=True)
        for d in ("so101_v30", "reachy2_apple_storage_v30", "unitree_g1_inspire_v21_subset"):
            p = SHARED / "lerobot" / d
            if p.is_dir():
                real.append(
                    {"dataset": d, **{tool: findings(tool, p.resolve(), bins, work)[2] for tool in TOOLS}}
                )
    doc = {"cases": rows, "real": real, "seconds": round(time.time() - started, 1)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    print()
    print("| base | planted defect | " + " | ".join(TOOLS) + " |")
    print("|---|---|" + "---|" * len(TOOLS))
    for r in rows:
        mark = " (sidecars)" if r["sidecar"] else ""
        print(f"| {r['base']} | {r['defect']}{mark} | " + " | ".join(r[t] for t in TOOLS) + " |")
    generic = [r for r in rows if not r["sidecar"]]
    for label, subset in (("**caught, all**", rows), ("**caught, LeRobot-level defects**", generic)):
        total = " | ".join(f"**{sum(r[t] == 'caught' for r in subset)} / {len(subset)}**" for t in TOOLS)
        print(f"| | {label} | {total} |")
    print()
    print("| dataset | " + " | ".join(TOOLS) + " |")
    print("|---|" + "---|" * len(TOOLS))
    for r in real:
        print(f"| {r['dataset']} | " + " | ".join(r[t].replace("|", "/") for t in TOOLS) + " |")
    print(f"\n{doc['seconds']} s; the numbers: {args.out}")


if __name__ == "__main__":
    main()
