"""``soft-diagnose --campaign DIR``: every bag of a directory diagnosed alone, one summary table."""

from __future__ import annotations

import json
import os
from pathlib import Path

from soft_model.tools import diagnose_cli

ROOT = Path(__file__).resolve().parent.parent
MODEL = str(ROOT / "config" / "models" / "trunk_baseline.yaml")


def test_campaign_table_has_one_row_per_bag_and_names_a_bad_one(tmp_path: Path, capsys) -> None:
    camp = tmp_path / "lab"
    camp.mkdir()
    for b in ("none_train", "sensor_bias_train"):
        os.symlink(ROOT / "bags" / b, camp / b)
    (camp / "notes.txt").write_text("not a bag")
    bad = camp / "wrong_robot"
    bad.mkdir()
    (bad / "wrong_robot.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)  # a bag file with nothing in it
    out = tmp_path / "c.json"
    rc = diagnose_cli.main([
        "--campaign", str(camp), "--model", MODEL, "--no-rank", "--no-residual", "--workers", "1",
        "--json", str(out), "--report", str(tmp_path / "rep"), "--quiet",
    ])
    text = capsys.readouterr().out
    assert rc == 0, text
    rows = {Path(r["bag"]).name: r for r in json.loads(out.read_text())["campaign"]}
    assert set(rows) == {"none_train", "sensor_bias_train", "wrong_robot"}
    # the baseline is the truth of none_train; sensor_bias_train has offsets the baseline lacks
    assert rows["none_train"]["error"] == "" and rows["sensor_bias_train"]["error"] == ""
    assert rows["none_train"]["nrmse"] < rows["sensor_bias_train"]["nrmse"]
    assert rows["wrong_robot"]["nrmse"] is None and rows["wrong_robot"]["error"]
    assert "| none_train |" in text and "not diagnosed" in text
    assert (tmp_path / "rep" / "index.html").exists() and (tmp_path / "rep" / "nrmse.png").exists()


def test_campaign_of_an_empty_directory_is_one_line(tmp_path: Path, capsys) -> None:
    rc = diagnose_cli.main(["--campaign", str(tmp_path), "--model", MODEL, "--no-rank", "--quiet"])
    assert rc != 0 and "no bags" in capsys.readouterr().err
