"""The two examples of docs/python.md run as written with the interpreter under test."""
import json
import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("torch")

DOC = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "python.md")


def example(name: str) -> str:
    text = open(DOC, encoding="utf-8").read()
    match = re.search(r"<!-- example: " + name + r" -->\n```python\n(.*?)```", text, re.S)
    assert match, f"docs/python.md has no example '{name}'"
    return match.group(1)


def run(code: str, tmp_path, *args: str) -> str:
    script = tmp_path / "example.py"
    script.write_text(code)
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_score_example(tmp_path, dataset_dir):
    out = run(example("score"), tmp_path, dataset_dir, str(tmp_path / "pred"))
    assert "'iou3d':" in out and os.path.isfile(tmp_path / "pred" / "manifest.json")
    manifest = json.load(open(tmp_path / "pred" / "manifest.json"))
    assert manifest["uses_gt_masks"] is True and manifest["dataset"]["path"] == os.path.abspath(dataset_dir)
    assert len(example("score").strip().splitlines()) <= 15  # issue 15: a 15-line example


def test_train_example(tmp_path, dataset_dir):
    out = run(example("train"), tmp_path, dataset_dir)
    assert "torch.Size([4, 3, 168, 224])" in out and "foxA_walk_follow" in out
