"""Contracts whose retained starts stay where the tiers put them: `tiers.keyframe_shift_max_frames: 0` turns
off t3_keyframe_start, for tests of what pass 2 does with a cut that misses a source video's keyframe."""

from pathlib import Path


def exact_starts(contract: Path) -> None:
    text = contract.read_text()
    assert "\ntiers:\n" in text and "keyframe_shift_max_frames" not in text, contract
    contract.write_text(text.replace("\ntiers:\n", "\ntiers:\n  keyframe_shift_max_frames: 0\n", 1))
