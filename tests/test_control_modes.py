"""Mode changes (paper 2.8.2): zero / ready / drop / stopped and the collaborative switch."""

from __future__ import annotations

import pytest

from palmpick.control.modes import ModeError, ModeMachine


def test_allowed_changes_and_history():
    m = ModeMachine()
    assert m.mode == "zero" and not m.collaborative
    assert m.change("ready", "switch on")
    assert m.change("drop", "pick")
    assert m.change("ready", "pick done")
    assert m.change("zero", "rest")
    assert [h[:2] for h in m.history] == [
        ("zero", "ready"),
        ("ready", "drop"),
        ("drop", "ready"),
        ("ready", "zero"),
    ]
    assert not m.change("zero")  # already there


@pytest.mark.parametrize("start,to", [("zero", "drop"), ("drop", "zero"), ("idle", "drop")])
def test_forbidden_changes(start, to):
    m = ModeMachine(mode=start)
    with pytest.raises(ModeError, match=f"cannot change from {start} to {to}"):
        m.change(to)


def test_stop_and_zero_switch_collaboration_off():
    m = ModeMachine(mode="ready", collaborative=True)
    m.change("stopped")
    assert not m.collaborative
    with pytest.raises(ModeError, match="unknown mode"):
        m.change("dance")
