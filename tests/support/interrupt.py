"""A command interrupted as a user does it: started in a session of its own (so SIGINT reaches
its whole process group, as Ctrl-C does), sent SIGINT once it has shown a given line and had
some more time, then timed until it is gone."""
from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass


@dataclass
class Interrupted:
    returncode: int | None          # None: still running when the wait ran out (then killed)
    stop_s: float                   # SIGINT to exit, wall
    stdout: str
    stderr: str


def interrupt_after(argv: list[str], line: str, then_s: float, wait_s: float,
                    env: dict | None = None, cwd=None, start_s: float = 300.0) -> Interrupted:
    """Run ``argv``; ``then_s`` after ``line`` first appears on its stderr, SIGINT its group and
    wait up to ``wait_s`` for it to exit (SIGKILL after that)."""
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    out, err = bytearray(), bytearray()
    fds = {proc.stdout.fileno(): out, proc.stderr.fileno(): err}
    seen, deadline = None, time.monotonic() + start_s

    def read(timeout: float) -> None:
        ready, _, _ = select.select(list(fds), [], [], timeout)
        for fd in ready:
            fds[fd].extend(os.read(fd, 65536))

    while proc.poll() is None and time.monotonic() < deadline:
        read(0.05)
        if seen is None and line.encode() in err:
            seen = time.monotonic()
        if seen is not None and time.monotonic() - seen >= then_s:
            break
    if proc.poll() is not None:
        raise AssertionError(f"{argv} ended before it could be interrupted: {err.decode()}")
    if seen is None:
        proc.kill()
        raise AssertionError(f"{argv}: no {line!r} within {start_s:g} s: {err.decode()}")
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    while proc.poll() is None and time.monotonic() - sent < wait_s:
        read(0.05)
    stop_s = time.monotonic() - sent
    code = proc.poll()
    if code is None:
        os.killpg(proc.pid, signal.SIGKILL)
    rest_out, rest_err = proc.communicate()
    return Interrupted(code, stop_s, (out + rest_out).decode(errors="replace"),
                       (err + rest_err).decode(errors="replace"))


FURUTA = [sys.executable, "-m", "ros_ws.cli"]
