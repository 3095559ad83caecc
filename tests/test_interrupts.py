"""Ctrl-C is never lost: held across steps that cannot take it, re-raised where a library swallowed it."""

from __future__ import annotations

import os
import signal
import time

import pytest

from quatgrasp.interrupts import interrupts_held, interrupts_kept

pytestmark = pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="POSIX signal masks")


def _ctrl_c() -> None:
    """SIGINT to this process, as a terminal's Ctrl-C sends it, given time to be handled."""
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)


def _blocked() -> bool:
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_a_held_ctrl_c_waits_for_the_step_and_is_then_raised():
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with interrupts_held():
            assert _blocked()  # a process started here is born with it blocked
            _ctrl_c()
            reached_the_end = True
    assert reached_the_end and not _blocked()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_step_held_without_ctrl_c_changes_nothing():
    with interrupts_held():
        pass
    assert not _blocked() and signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_swallowed_ctrl_c_is_raised_again_by_the_check():
    with interrupts_kept() as check:
        check()  # nothing yet
        try:  # a library that catches BaseException around its own work
            _ctrl_c()
        except BaseException:  # noqa: BLE001 - what trimesh does on its optional imports
            pass
        with pytest.raises(KeyboardInterrupt):
            check()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_kept_ctrl_c_still_raises_at_once():
    with pytest.raises(KeyboardInterrupt):
        with interrupts_kept():
            _ctrl_c()
            pytest.fail("the Ctrl-C did not stop the block")


def test_a_ctrl_c_while_the_command_line_loads_exits_130_without_a_traceback(monkeypatch):
    import builtins

    from quatgrasp.__main__ import main

    real_import = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name == "quatgrasp.cli":
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", interrupted)
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 130


def test_a_ctrl_c_in_the_fragile_imports_exits_130_before_the_command_runs(monkeypatch, tmp_path):
    from typer.testing import CliRunner

    from quatgrasp import interrupts
    from quatgrasp.cli import app

    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(interrupts, "import_fragile_modules", interrupted)
    result = CliRunner().invoke(app, ["run", "configs/example.yaml", "--out", str(tmp_path)])
    assert result.exit_code == 130
    assert "interrupted before the command started: nothing was written" in result.output
    assert "Traceback" not in result.output and not any(tmp_path.iterdir())
