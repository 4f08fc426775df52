"""Compiled and planned artefacts are built before a node needs them: from an empty cache,
``furuta model build`` solves and compiles them, and a node started afterwards loads them
instead of compiling (its log says so).

The compiler the build finds is gcc at -O0 here (a wrapper first on PATH): the cache's key is
the generated source and the project's flags, so what is compiled and where it is found are
the same; only how fast the code runs differs, which this test does not judge (the -O2 build
of the NMPC swing-up alone takes minutes)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

FURUTA = str(Path(sys.executable).parent / "furuta")


def _node_log(name: str, env: dict, *params: str, needle: str, timeout_s: float = 120.0) -> str:
    """Start `furuta node NAME`, read its log until ``needle`` appears, stop it; the log."""
    proc = subprocess.Popen([FURUTA, "node", name, "--ros-args",
                             *[a for p in params for a in ("-p", p)]], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, deadline = [], time.monotonic() + timeout_s
    try:
        for line in proc.stdout:
            lines.append(line)
            if needle in line or time.monotonic() > deadline:
                break
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    return "".join(lines)


def _unoptimising_gcc(folder: Path) -> str:
    """A folder holding `gcc` that compiles as the real one with -O0 last (gcc takes the last
    -O); to be put first on PATH."""
    real = shutil.which("gcc")
    assert real is not None, "the build test needs gcc"
    folder.mkdir()
    wrapper = folder / "gcc"
    wrapper.write_text(f'#!/bin/sh\nexec "{real}" "$@" -O0\n')
    wrapper.chmod(0o755)
    return str(folder)


def test_a_node_started_after_the_build_compiles_nothing(tmp_path, ros_domain):
    env = dict(os.environ, FURUTA_CACHE_DIR=str(tmp_path / "cache"),
               ROS_DOMAIN_ID=str(ros_domain),
               PATH=_unoptimising_gcc(tmp_path / "bin") + os.pathsep + os.environ["PATH"])
    built = subprocess.run([FURUTA, "model", "build"], env=env, capture_output=True, text=True,
                           timeout=1200)
    assert built.returncode == 0, built.stderr
    assert "built the T-NMPC" in built.stderr and "built the NMPC swing-up" in built.stderr
    assert "(code compiled)" in built.stderr          # from nothing: it did compile
    again = subprocess.run([FURUTA, "model", "build"], env=env, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0 and again.stderr.count(": built") == 2, again.stderr
    log = _node_log("tnmpc", env, needle="T-NMPC ready")
    assert "T-NMPC ready (code: cached)" in log, log
    log = _node_log("swing_up", env, "controller:=nmpc", needle="NMPC swing-up ready")
    assert "NMPC swing-up ready (code: cached)" in log, log
