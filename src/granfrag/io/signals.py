"""Stopping a run cleanly on Ctrl-C (SIGINT) and SIGTERM (what batch schedulers send).

Inside :func:`catch_stop_signals` the first SIGINT or SIGTERM only sets a flag: the run stops at
its next observer call (between compiled chunks, where the state is whole), writes a checkpoint,
closes its outputs and says "interrupted" (SIGINT) or "terminated" (SIGTERM).  A second signal
stops at once (KeyboardInterrupt), which the atomic writers survive.  The handlers are installed
even where the signal was ignored, as it is for a job started in the background from a script
(``granfrag run ... &``), and only in the main thread (a run in a worker thread keeps Python's
own handling).  :func:`interrupt_on_sigint` gives a command that stops by KeyboardInterrupt
(``granfrag sweep``) the same reach.
"""
from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

#: Run status and exit status of each stop signal.
STOP_STATUS = {"SIGINT": ("interrupted", 130), "SIGTERM": ("terminated", 143)}


class StopRequested(Exception):
    """Raised by an observer once a stop signal has arrived; ``signal_name`` says which."""

    def __init__(self, signal_name: str):
        self.signal_name = signal_name
        self.status = STOP_STATUS[signal_name][0]
        super().__init__(f"stopped by {signal_name}")


class StopFlag:
    """Set by the first stop signal; ``signal_name`` is None until then."""

    def __init__(self):
        self.signal_name: str | None = None

    @property
    def requested(self) -> bool:
        return self.signal_name is not None

    def request(self, signal_name: str) -> None:
        self.signal_name = signal_name

    def check(self) -> None:
        """Raise :class:`StopRequested` if a stop was asked for."""
        if self.signal_name is not None:
            raise StopRequested(self.signal_name)


@contextmanager
def _handled(handler, signals):
    """Inside the block ``handler`` handles each of ``signals``, also where a signal was ignored
    at start-up; the previous handlers come back after it.  In the main thread only (Python
    allows handlers nowhere else): elsewhere the block runs with the handling as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def catch_stop_signals(flag: StopFlag | None = None):
    """Handle SIGINT and SIGTERM by setting ``flag`` (module docstring); yields the flag."""
    flag = flag or StopFlag()

    def handler(signum, frame):
        name = signal.Signals(signum).name
        if flag.requested:
            raise KeyboardInterrupt(f"second stop signal ({name})")
        flag.request(name)
        try:
            sys.stderr.write(f"granfrag: {name} received: stopping at the next safe point (after "
                             f"the current chunk of steps, with a checkpoint); {name} again stops "
                             "at once\n")
            sys.stderr.flush()
        except (OSError, ValueError):
            pass

    with _handled(handler, (signal.SIGINT, signal.SIGTERM)):
        yield flag


@contextmanager
def interrupt_on_sigint():
    """Inside the block SIGINT raises KeyboardInterrupt (Python's own handler), also where the
    signal was ignored at start-up, as it is for a job started in the background from a script;
    in the main thread only."""
    with _handled(signal.default_int_handler, (signal.SIGINT,)):
        yield
