"""The corpus report renders: HTML referencing every plot, each plot a real image, the numbers of the data."""

import json
import re
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from dataengine.corpus.mixture import build as build_mixture
from dataengine.corpus.report import build
from validator.core import validate


@pytest.mark.slow
def test_report_renders_with_plots(synth_dataset, tmp_path):
    mix = tmp_path / "mixture.json"
    mix.write_text(json.dumps(build_mixture([synth_dataset], cap=1.0)))
    val = tmp_path / "validation.json"
    val.write_text(validate([synth_dataset], workers=1).to_json())
    page = build([synth_dataset], tmp_path / "report", mix, val)
    text = page.read_text()
    images = re.findall(r"src='([^']+\.png)'", text)
    assert {"hours_mixture.png", "episodes.png", "trims_rates.png", "dist_synth_ros2_mcap.png"} <= set(images)
    for name in images:
        img = cv2.imread(str(page.parent / name))
        assert img is not None and img.shape[0] > 200 and img.shape[1] > 400, name
        assert img.std() > 10, f"{name} is blank"
    # numbers from the dataset: 5 retained and 3 rejected episodes, 730 frames, the rejection reasons
    assert "730 frames, 5 retained and 3 rejected" in text
    assert "100.0%" in text and "valid" in text and "stats.match" in text


@pytest.mark.slow
def test_report_cli_and_bad_input(synth_dataset, tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "report", str(synth_dataset), "-o", str(tmp_path / "r")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "no validator report given" in (tmp_path / "r" / "index.html").read_text()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "report",
            str(tmp_path / "none"),
            "-o",
            str(tmp_path / "r2"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "not a converted dataset" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian chromium is not installed")
def test_report_screenshot_in_headless_chromium(synth_dataset, tmp_path):
    page = build([synth_dataset], tmp_path / "report")
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            "chromium",
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1200,1600",
            f"--screenshot={shot}",
            page.as_uri(),
        ],
        capture_output=True,
        timeout=120,
    )
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (1600, 1200)
    # the page drew its plots: plenty of non-white pixels, several distinct colours
    assert (img < 200).any(axis=2).mean() > 0.05
    assert len(np.unique(img.reshape(-1, 3)[::50], axis=0)) > 50
