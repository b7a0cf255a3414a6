"""bench/ik_table.py: the results document's IK table and goals come from one saved run, nothing typed by
hand; the hand-written text around them stays as it is. No bench is run here (a saved line is used)."""

import copy
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def table():
    spec = importlib.util.spec_from_file_location("ik_table", ROOT / "bench" / "ik_table.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def saved():
    return json.loads((ROOT / "bench" / "results" / "ik.json").read_text())


def test_the_doc_is_rewritten_between_its_markers_only(table, saved, tmp_path):
    doc = tmp_path / "results.md"
    text = (ROOT / "docs" / "results.md").read_text()
    doc.write_text(text)
    table.rewrite_doc(saved, doc)
    new = doc.read_text()
    head, _, rest = text.partition(table.BEGIN)
    _, _, tail = rest.partition(table.END)
    assert new.startswith(head + table.BEGIN) and new.endswith(table.END + tail)
    block = new[len(head) : len(new) - len(tail)]
    pp, ratios = saved["palmpick"], saved["ratios"]
    # the figures of the block are the saved run's
    assert f"{pp['batch_us']:.4f}" in block and f"{ratios['batch_vs_reference']:,.0f}x" in block
    assert f"load average {saved['machine']['load_average'][0]:.2f}" in block
    # rewriting again from the same run changes nothing
    table.rewrite_doc(saved, doc)
    assert doc.read_text() == new


def test_the_committed_doc_is_the_committed_run(table, saved):
    # docs/results.md's generated part is what bench/results/ik.json renders to (one run, both files)
    text = (ROOT / "docs" / "results.md").read_text()
    block = text.partition(table.BEGIN)[2].partition(table.END)[0]
    assert block.strip() == table.generated(saved).strip()


def test_each_goal_is_called_met_only_when_it_is(table, saved):
    from palmpick.benchmarks.ik import GOALS

    ref_us = saved["peers"][saved["ratios"]["reference_peer"]]["us"]
    for batch_ns, met in [
        (ref_us / GOALS["batch_vs_reference"] * 1000 * 0.99, True),
        (ref_us * 1000 / 500, False),
    ]:
        run = copy.deepcopy(saved)
        run["palmpick"]["batch_us"] = batch_ns / 1000
        run["ratios"]["batch_vs_reference"] = ref_us / run["palmpick"]["batch_us"]
        line = next(ln for ln in table.render_goals(run).splitlines() if ln.startswith("- Batch"))
        assert ("**not met**" in line) == (not met), line


def test_the_startup_goal_is_called_met_only_when_it_is(table, saved):
    from palmpick.benchmarks.ik import GOAL_STARTUP_S

    run = copy.deepcopy(saved)
    floor = {"min": 0.01, "median": 0.012, "max": 0.02, "n": 7}
    for median, met in [(GOAL_STARTUP_S * 0.9, True), (GOAL_STARTUP_S * 1.1, False)]:
        run["startup"] = {
            "command": "palmpick ik 0 0.3 0.1 --json",
            "ik_s": {"min": median * 0.9, "median": median, "max": median * 1.2, "n": 7},
            "python_s": floor,
            "python_numpy_s": {**floor, "median": 0.08},
        }
        line = next(ln for ln in table.render_goals(run).splitlines() if ln.startswith("- Startup"))
        assert ("**not met**" in line) == (not met), line
        assert f"{median:.3f} s" in line and "0.068 s more" in line
