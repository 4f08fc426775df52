"""CasADi and Ctrl-C. CasADi checks Python's pending signals during its calls, and what it does
with a SIGINT it finds there depends on the call:

* a numeric call (a QP, IPOPT) hands it back as a ``RuntimeError`` whose message ends in
  ``KeyboardInterrupt``, which code that reads a RuntimeError as "this solve failed" would
  swallow: such code passes the error through ``raise_if_interrupt`` first;
* IPOPT takes it as "stop this solve" and returns, with a warning and a status that also
  stands for other failures: a solve runs inside ``interruptible_solve``, which notes the
  SIGINT and raises it once the solver has returned;
* a symbolic call (``jacobian``, ``+`` on expressions) can lose it outright (measured: most
  SIGINTs that land in a loop of them; the wrapper's fall-back to another overload or to the
  reflected operator is the likely path). Code that builds expressions runs inside
  ``deferred_interrupt``: a SIGINT there is noted, not raised, and acts once the block is done.
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager


def is_interrupt(exc: BaseException) -> bool:
    """True for CasADi's form of a KeyboardInterrupt."""
    return isinstance(exc, RuntimeError) and str(exc).rstrip().endswith("KeyboardInterrupt")


def raise_if_interrupt(exc: BaseException) -> None:
    """Re-raise CasADi's form of a KeyboardInterrupt as the KeyboardInterrupt it is."""
    if is_interrupt(exc):
        raise KeyboardInterrupt from exc


@contextmanager
def deferred_interrupt():
    """SIGINT during the block is held and handed to the handler that was in place (Python's
    KeyboardInterrupt, or a node's own) when the block ends. Outside the main thread, where
    no signal handler runs, it does nothing. Also a decorator."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _hand_on(caught, previous)


@contextmanager
def interruptible_solve():
    """A SIGINT during the block acts at once, as Python's KeyboardInterrupt (a solver that
    checks for signals stops), and is also noted: if the block then ends without it (IPOPT
    returns a stopped solve, or Opti raises its own error for it), it is handed to the handler
    that was in place. Outside the main thread, or where SIGINT is ignored (a background job
    of a script), it does nothing. Also a decorator."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        yield
        return
    caught: list = []

    def note(signum, frame):
        caught.append(frame)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield
    finally:
        # also when the block raised: Opti turns the KeyboardInterrupt raised inside IPOPT
        # into a RuntimeError ("NonIpopt_Exception_Thrown"), which the noted SIGINT replaces
        signal.signal(signal.SIGINT, previous)
        _hand_on(caught, previous)


@contextmanager
def interrupt_at_safe_points():
    """A SIGINT during the block is noted, not raised where it lands, and raised as a
    KeyboardInterrupt by the next call of the ``check`` the block is given, at a point the
    code chose. Raised inside one of rclpy's C++ calls (taking a message), a
    KeyboardInterrupt surfaces as pybind11's RuntimeError "Unable to convert call argument",
    not as itself. A SIGINT no check has raised goes to the handler that was in place when
    the block ends. Outside the main thread, or where SIGINT is ignored, it does nothing."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        yield lambda: None
        return
    caught: list = []
    raised: list = []

    def check() -> None:
        if caught and not raised:
            raised.append(True)
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        yield check
    finally:
        signal.signal(signal.SIGINT, previous)
        if not raised:
            _hand_on(caught, previous)


def _hand_on(caught: list, previous) -> None:
    """A SIGINT noted while ``previous`` was set aside goes to it now: a Python handler is
    called, the default action is taken by signalling this process again."""
    if caught and callable(previous):
        previous(signal.SIGINT, caught[0])
    elif caught and previous == signal.SIG_DFL:
        os.kill(os.getpid(), signal.SIGINT)
