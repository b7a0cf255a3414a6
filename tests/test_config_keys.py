"""The robot config refuses what it does not know: a misspelt key, an unknown section, a file cut short.

A typo in the robot file drives a real servo wrong in silence (`ofset_deg = 10` left the offset at 0), so
every section checks its keys with palmpick.fields.reject_unknown, and the error names the file, the
section, the key and the closest known key. The keep-out boxes are never defaulted away by a cut file.
"""

from __future__ import annotations

import tomllib

import pytest

from palmpick.config import PROTOCOL1_BAUDS, RobotConfig, load_config
from palmpick.errors import ConfigError
from tests.conftest import REPO

PAPER = REPO / "src" / "palmpick" / "configs" / "paper.toml"


def test_every_key_of_the_paper_config_misspelt_is_refused_by_name(record_property):
    """Each key of paper.toml (every table, every array entry) misspelt in turn: refused, naming the
    section and the key, suggesting the right one."""
    raw = tomllib.loads(PAPER.read_text())
    paths = list(_key_paths(raw, ()))
    refused = 0
    for path in paths:
        bad = _with_misspelt(raw, path)
        with pytest.raises(ConfigError) as err:
            RobotConfig.from_dict(bad)
        wrong = path[-1] + path[-1][-1]  # offset_deg -> offset_degg
        msg = str(err.value)
        assert f"'{wrong}'" in msg and f"did you mean {path[-1]}?" in msg, (path, msg)
        refused += 1
    print(f"{refused} keys of paper.toml misspelt in turn, each refused by name")
    record_property("misspelt_keys", refused)
    assert refused == len(paths) > 100


def _key_paths(node, prefix):
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*prefix, k)
            yield from _key_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            if isinstance(v, dict):
                yield from _key_paths(v, (*prefix, i))


def _with_misspelt(raw, path):
    import copy

    out = copy.deepcopy(raw)
    node = out
    for k in path[:-1]:
        node = node[k]
    node[path[-1] + path[-1][-1]] = node.pop(path[-1])
    return out


def test_the_unknown_key_error_names_the_file(tmp_path):
    p = tmp_path / "mine.toml"
    paper = PAPER.read_text()
    p.write_text(paper.replace("offset_deg = 0.0", "ofset_deg = 10.0", 1))
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert str(err.value) == (f"{p}: arm.joints[2]: unknown keys ['ofset_deg'] (did you mean offset_deg?)")
    assert err.value.field == "arm.joints[2]"


def test_no_keepout_boxes_only_on_purpose(tmp_path):
    paper = PAPER.read_text()
    head = paper[: paper.index("[[safety.keepout]]")]
    tail = paper[paper.index("# Interaction box") :]
    silent = tmp_path / "silent.toml"
    silent.write_text(head + tail)
    with pytest.raises(ConfigError, match=r"safety.keepout: missing.*keepout = \[\]"):
        load_config(silent)
    on_purpose = tmp_path / "none.toml"
    on_purpose.write_text(head.replace("[safety]\n", "[safety]\nkeepout = []\n") + tail)
    assert load_config(on_purpose).safety.keepout == ()
    assert [b.name for b in load_config().safety.keepout] == ["pedestal", "basket"]


def test_a_section_registers_once_and_an_unknown_one_is_refused():
    """RobotConfig.sections() is the top-level check's list: a section not written in the file takes its
    defaults, a table of another name is refused with the list."""
    raw = tomllib.loads(PAPER.read_text())
    assert set(raw) < RobotConfig.sections()
    for section in RobotConfig.sections() - set(raw):
        assert RobotConfig.from_dict({**raw, section: {}}).raw[section] == {}
    with pytest.raises(ConfigError) as err:
        RobotConfig.from_dict({**raw, "hands": {}})
    assert "unknown keys ['hands'] (did you mean hand?)" in str(err.value)


@pytest.mark.parametrize("baud", [12345, 117_647, 2_000_000, 0, True, 57_600.0])
def test_bus_baud_is_one_the_e_manual_lists(baud):
    raw = tomllib.loads(PAPER.read_text())
    raw["bus"]["baud"] = baud
    with pytest.raises(ConfigError, match="bus.baud: must be a Protocol 1.0 baud rate"):
        RobotConfig.from_dict(raw)


def test_every_listed_baud_loads():
    raw = tomllib.loads(PAPER.read_text())
    for baud in PROTOCOL1_BAUDS:
        raw["bus"]["baud"] = baud
        assert RobotConfig.from_dict(raw).bus.baud == baud
    # each is a Baud Rate register value's rate, bps = 2,000,000 / (value + 1), within the e-manual's 3 %
    for baud in PROTOCOL1_BAUDS:
        value = round(2_000_000 / baud) - 1
        assert 0 <= value <= 254 and abs(2_000_000 / (value + 1) - baud) <= 0.03 * baud


def test_a_text_that_is_not_toml_or_not_text_names_the_file(tmp_path):
    binary = tmp_path / "robot.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="robot.toml: not a text file"):
        load_config(binary)
    with pytest.raises(ConfigError, match="is not a file"):
        load_config(tmp_path)
