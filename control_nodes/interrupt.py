"""CasADi and Ctrl-C: a SIGINT that arrives while a CasADi function runs comes back as a
``RuntimeError`` whose message ends in ``KeyboardInterrupt`` (CasADi checks Python's pending
signals during a call). Code that reads a RuntimeError as "this solve failed" would swallow the
user's Ctrl-C and go on; it passes the error through ``raise_if_interrupt`` first."""
from __future__ import annotations


def is_interrupt(exc: BaseException) -> bool:
    """True for CasADi's form of a KeyboardInterrupt."""
    return isinstance(exc, RuntimeError) and str(exc).rstrip().endswith("KeyboardInterrupt")


def raise_if_interrupt(exc: BaseException) -> None:
    """Re-raise CasADi's form of a KeyboardInterrupt as the KeyboardInterrupt it is."""
    if is_interrupt(exc):
        raise KeyboardInterrupt from exc
