"""Ctrl-C that reaches the command whatever it lands in.

Some steps cannot take a KeyboardInterrupt in the middle: MuJoCo's extension module fails to initialise
(`ImportError: initialization failed`), trimesh imports its optional dependencies (networkx among them)
under `except BaseException` and so swallows the interrupt, and a worker process being started would
inherit Ctrl-C before it can ignore it. Inside `interrupts_held` a Ctrl-C is only noted, and SIGINT is
blocked in this thread (so processes started meanwhile are born with it blocked, until
`quatgrasp.workers.become_worker` ignores it); it is raised, as the KeyboardInterrupt it would have
been, as soon as the step is over. Long work that cannot be held (a run's simulations) uses
`interrupts_kept`: Ctrl-C raises at once as usual and is also noted, so that a library that caught the
KeyboardInterrupt cannot make it lost.
"""

from __future__ import annotations

import importlib
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: The third-party modules whose import loses a Ctrl-C (see above); the command line imports them held.
FRAGILE_IMPORTS = ("mujoco", "trimesh")


@contextmanager
def interrupts_held() -> Iterator[None]:
    """Run the block with Ctrl-C held; one that came meanwhile is handled, as before, when it ends.

    Only the main thread handles signals, so elsewhere the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if hasattr(signal, "pthread_sigmask") \
        else None
    try:
        yield
    finally:
        if blocked is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)  # a pending Ctrl-C is noted now
        signal.signal(signal.SIGINT, previous)
    if caught and callable(previous):
        previous(signal.SIGINT, None)


@contextmanager
def interrupts_kept() -> Iterator[Callable[[], None]]:
    """Run the block with every Ctrl-C noted as it is handled; the check it yields raises KeyboardInterrupt
    again when one was noted (call it where the work can stop: one a library swallowed stops it there).

    Outside the main thread nothing is noted and the check does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: None
        return
    caught: list[int] = []
    previous = signal.getsignal(signal.SIGINT)

    def note(signum: int, frame: object) -> None:
        caught.append(signum)
        if callable(previous):
            previous(signum, frame)

    def check() -> None:
        if caught:
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note)
    try:
        yield check
    finally:
        signal.signal(signal.SIGINT, previous)


def import_fragile_modules() -> None:
    """Import `FRAGILE_IMPORTS` with Ctrl-C held (cheap once they are loaded)."""
    with interrupts_held():
        for name in FRAGILE_IMPORTS:
            importlib.import_module(name)
