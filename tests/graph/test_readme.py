"""Every ``furuta`` command the README shows, run as a user would in a clone (the committed
reference run copied beside it, so nothing committed is touched): it starts, and either ends
cleanly or, if it is a long one, stops cleanly when interrupted (SIGINT, as Ctrl-C) a few
seconds in; an error is one line, never a traceback. A refactor cannot break one unseen."""
from __future__ import annotations

import os
import re
import select
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support import ROOT

FURUTA = str(Path(sys.executable).parent / "furuta")
RUNNING_S = 3.0           # a command still running this long after its first output is stopped


def readme_commands() -> list[str]:
    """The furuta commands of the README's code blocks and inline code (not those with a
    placeholder in capitals), comments cut."""
    text = (ROOT / "README.md").read_text()
    found = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        found += [line.split("  #")[0].strip() for line in block.splitlines()
                  if line.strip().startswith("furuta ")]
    found += [" ".join(c.split()) for c in re.findall(r"`(furuta [^`]+)`", text)
              if not re.search(r"[A-Z]{3,}", c)]
    return list(dict.fromkeys(found))


def test_the_readme_shows_commands():
    assert len(readme_commands()) >= 10


@pytest.mark.parametrize("command", readme_commands())
def test_a_readme_command_starts_and_ends_cleanly(command, tmp_path, ros_domain):
    argv = [FURUTA if a == "furuta" else a for a in shlex.split(command)]
    shutil.copytree(ROOT / "bags" / "reference", tmp_path / "bags" / "reference")  # as a clone
    env = dict(os.environ, FURUTA_BAGS_DIR=str(tmp_path / "bags"), ROS_DOMAIN_ID=str(ros_domain))
    proc = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    fd_out, fd_err = proc.stdout.fileno(), proc.stderr.fileno()
    chunks: dict[int, list[bytes]] = {fd_out: [], fd_err: []}
    started, deadline = None, time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        ready, _, _ = select.select(list(chunks), [], [], 0.1)
        for fd in ready:
            data = os.read(fd, 65536)
            if data:
                chunks[fd].append(data)
                started = started or time.monotonic()
        if started and time.monotonic() - started > RUNNING_S:
            break
    interrupted = proc.poll() is None
    if interrupted:
        os.killpg(proc.pid, signal.SIGINT)
    rest_out, rest_err = proc.communicate(timeout=60)
    out = b"".join(chunks[fd_out]) + rest_out
    err = b"".join(chunks[fd_err]) + rest_err
    stdout, stderr = out.decode(errors="replace"), err.decode(errors="replace")
    assert "Traceback" not in stderr + stdout, stderr
    if interrupted:
        assert proc.returncode in (0, 1, 130), (proc.returncode, stderr)
    else:
        assert proc.returncode == 0, stderr
