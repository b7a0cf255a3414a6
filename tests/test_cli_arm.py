"""The arm's commands and their output (docs/architecture.md, "What the commands print"): ik, ik --json -, table2, workspace, bench ik."""

import json

import pytest

from tests.conftest import run_cli


def lines(out: str) -> list[dict]:
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def test_ik_json_contract():
    res = run_cli("ik", "-0.35", "0.23", "0.25", "--json")
    assert res.returncode == 0, res.stderr
    (obj,) = lines(res.stdout)
    assert set(obj) >= {"target_m", "joints_deg", "reason", "candidates", "rejected"}
    assert obj["reason"] is None
    assert obj["joints_deg"] == pytest.approx([146.7, 59.5, -51.6, -7.9], abs=0.05)
    assert {c["branch"] for c in obj["candidates"]} == {"atan2/theta3-", "atan2/theta3+"}
    reasons = sorted(r["reason"] for r in obj["rejected"])
    assert reasons == ["out_of_reach", "out_of_reach", "theta3_range"]


def test_ik_unreachable_is_an_answer_not_a_crash():
    res = run_cli("ik", "1", "1", "1", "--json")
    assert res.returncode == 1
    (obj,) = lines(res.stdout)
    assert obj["joints_deg"] is None and obj["reason"] == "out_of_reach"
    assert "Traceback" not in res.stderr


def test_ik_prev_chooses_the_nearest():
    res = run_cli("ik", "-0.05", "0", "0.3", "--prev", "10", "160", "-70", "-90", "--json")
    (obj,) = lines(res.stdout)
    assert abs(obj["joints_deg"][0]) < 1e-6
    assert "not_nearest" in [r["reason"] for r in obj["rejected"]]


def test_ik_stdin_batch_in_order_with_errors():
    stdin = "-0.45 0.01 0.05\nnot a point\n0.01 0.37 0.35\n1 2\n0.3 nan 0.1\n2 2 2\n"
    res = run_cli("ik", "--json", "-", stdin=stdin)
    assert res.returncode == 0, res.stderr
    objs = lines(res.stdout)
    assert len(objs) == 6
    assert objs[0]["joints_deg"] == pytest.approx([178.7, 32.4, -70.3, 37.9], abs=0.05)
    assert objs[1] == {"input": "not a point", "error": objs[1]["error"]} and objs[1]["error"]
    assert objs[2]["joints_deg"] == pytest.approx([88.5, 59.4, -15.1, -44.3], abs=0.05)
    assert objs[3]["input"] == "1 2" and "3 numbers" in objs[3]["error"]
    assert objs[4]["input"] == "0.3 nan 0.1" and "finite" in objs[4]["error"]
    assert objs[5]["reason"] == "out_of_reach"


def test_ik_rejects_garbage_arguments():
    res = run_cli("ik", "1", "x", "2")
    assert res.returncode == 2 and "ik:" in res.stderr


def test_table2_json_and_plot(tmp_path):
    png = tmp_path / "fig5.png"
    res = run_cli("table2", "--json", "--plot", str(png))
    assert res.returncode == 0, res.stderr
    objs = lines(res.stdout)
    rows = {o["point"]: o for o in objs if "point" in o}
    assert sorted(rows) == list("ABCDE")
    for name, row in rows.items():
        if name != "A":
            assert row["max_diff_deg"] < 0.1
    assert rows["A"]["joints_deg"][3] == pytest.approx(37.9, abs=0.05)
    assert objs[-1]["elbow_rotation_a_to_b_deg"]["random"] == pytest.approx(121.9, abs=0.05)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_workspace_plot_finds_the_sliver(tmp_path):
    png = tmp_path / "fig10.png"
    res = run_cli("workspace", "--plot", str(png), "--json")
    assert res.returncode == 0, res.stderr
    (obj,) = lines(res.stdout)
    assert 0 < obj["unreachable"] < 0.01 * obj["region_samples"]
    assert obj["unreachable_r_m"][1] < 0.25 and 0.03 < obj["unreachable_z_m"][0] < 0.07
    assert png.stat().st_size > 20_000


def test_bench_ik_quick_reports_peers():
    res = run_cli("bench", "ik", "--json", "--quick", timeout=300)
    assert res.returncode == 0, res.stderr
    (obj,) = lines(res.stdout)
    assert obj["palmpick"]["max_err_mm"] < 1e-6
    assert obj["palmpick"]["solved"] == 1.0
    for peer in ("roboticstoolbox.ik_LM", "roboticstoolbox.ikine_LM", "ikpy"):
        assert "us" in obj["peers"][peer], obj["peers"][peer]
    assert obj["peers"]["roboticstoolbox.ik_LM"]["success"] >= 0.9
