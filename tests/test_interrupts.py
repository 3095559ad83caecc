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
