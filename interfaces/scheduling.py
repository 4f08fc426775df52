"""Real-time scheduling of a node's threads (Linux SCHED_FIFO), and reading it back.

In a real-time run the loop's nodes (plant, estimator, controllers, supervisor) ask for
SCHED_FIFO once they are built: a woken thread then runs at once instead of waiting behind the
recorder or another process's time slice, which keeps the sensor-to-command latency's tail
short. (Lockstep runs stay at normal priority: as fast as they can go, a FIFO loop would leave
other processes, the recorder among them, little of the machine.)
The kernel's real-time throttling (sched_rt_runtime_us, 95 % by default) still leaves time to
everything else. Setting it needs CAP_SYS_NICE or an rtprio limit (``ulimit -r``); without
either, the node says so and runs at normal priority.

A real-time run at normal priority (SCHED_OTHER) asks instead for a short slice (Linux ≥ 6.12,
EEVDF: ``sched_attr.sched_runtime`` of a fair task is the slice it requests; no privilege
needed). EEVDF runs the task with the earliest virtual deadline, vruntime + slice / weight, so a
loop node woken by its input with a 0.1 ms slice preempts a task asking for the default slice
(0.7 ms and up) at once instead of at that task's next tick.
"""
from __future__ import annotations

import ctypes
import os
import platform
import resource
import struct
from collections import Counter

MAX_PRIORITY = 98         # 99 is the kernel's own (migration, watchdog threads)


def _threads(pid: int | str = "self") -> list[int]:
    try:
        return sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except FileNotFoundError:
        return []


def set_fifo(priority: int, pid: int | str = "self") -> int:
    """SCHED_FIFO at ``priority`` for every thread of the process; returns how many threads.

    Threads started later inherit it from the thread that starts them. Raises PermissionError
    (with what to grant) where the system does not allow it, ValueError for a bad priority.
    """
    if not 1 <= priority <= MAX_PRIORITY:
        raise ValueError(f"real-time priority {priority} is outside [1, {MAX_PRIORITY}]")
    done: set[int] = set()
    param = os.sched_param(priority)
    while True:          # again, in case a thread started while the others were being set
        todo = [t for t in _threads(pid) if t not in done]
        if not todo:
            return len(done)
        for tid in todo:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except ProcessLookupError:       # the thread ended meanwhile
                pass
            except PermissionError:
                raise PermissionError(
                    f"SCHED_FIFO priority {priority} not permitted (needs CAP_SYS_NICE or "
                    f"'ulimit -r' >= {priority}; 'ulimit -r' is "
                    f"{resource.getrlimit(resource.RLIMIT_RTPRIO)[0]})") from None
            done.add(tid)


def set_normal(pid: int | str = "self") -> int:
    """SCHED_OTHER for every thread of the process (as far as it is allowed); returns how
    many threads were set."""
    done = 0
    for tid in _threads(pid):
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            done += 1
        except (ProcessLookupError, PermissionError):
            pass
    return done


# sched_setattr / sched_getattr (no wrapper in Python's os module), by architecture
_SCHED_ATTR_CALLS = {"x86_64": (314, 315), "aarch64": (274, 275)}
_SCHED_ATTR = struct.Struct("IIQiIQQQII")     # struct sched_attr, version 1 (56 bytes)


def _sched_attr_calls() -> tuple[int, int]:
    calls = _SCHED_ATTR_CALLS.get(platform.machine())
    if calls is None:
        raise OSError(f"sched_setattr: no system call number known for {platform.machine()}")
    return calls


def fair_slice_us(tid: int = 0) -> float:
    """The slice (µs) a SCHED_OTHER thread asks for (0: this process's main thread)."""
    libc = ctypes.CDLL(None, use_errno=True)
    out = ctypes.create_string_buffer(_SCHED_ATTR.size)
    if libc.syscall(_sched_attr_calls()[1], tid, out, _SCHED_ATTR.size, 0) != 0:
        raise OSError(ctypes.get_errno(), f"sched_getattr: {os.strerror(ctypes.get_errno())}")
    return _SCHED_ATTR.unpack(out.raw)[5] / 1e3


def set_fair_slice(slice_us: float, pid: int | str = "self") -> int:
    """Ask for a slice of ``slice_us`` for every SCHED_OTHER thread of the process (threads
    started later inherit it); returns how many threads. OSError where the kernel does not
    take it (before Linux 6.12 the request is ignored: read back, it is not there)."""
    libc = ctypes.CDLL(None, use_errno=True)
    set_call, _ = _sched_attr_calls()
    done: set[int] = set()
    while True:          # again, in case a thread started while the others were being set
        todo = [t for t in _threads(pid) if t not in done]
        if not todo:
            break
        for tid in todo:
            try:
                if os.sched_getscheduler(tid) != os.SCHED_OTHER:
                    done.add(tid)
                    continue
                attr = _SCHED_ATTR.pack(_SCHED_ATTR.size, os.SCHED_OTHER, 0,
                                        os.getpriority(os.PRIO_PROCESS, tid), 0,
                                        round(slice_us * 1e3), 0, 0, 0, 0)
            except ProcessLookupError:       # the thread ended meanwhile
                done.add(tid)
                continue
            buf = ctypes.create_string_buffer(attr, _SCHED_ATTR.size)
            if libc.syscall(set_call, tid, buf, 0) != 0:
                errno = ctypes.get_errno()
                if errno != 3:                   # ESRCH: the thread ended meanwhile
                    raise OSError(errno, f"sched_setattr (slice {slice_us:g} µs): "
                                         f"{os.strerror(errno)}")
            done.add(tid)
    got = fair_slice_us(_threads(pid)[0]) if _threads(pid) else slice_us
    if abs(got - slice_us) > 0.5:
        raise OSError(f"a slice of {slice_us:g} µs was not taken (the kernel reports "
                      f"{got:g} µs; custom slices need Linux >= 6.12)")
    return len(done)


def describe(pid: int | str = "self") -> str:
    """How the process's threads are scheduled, e.g. 'SCHED_FIFO 20 (14 threads)',
    'SCHED_OTHER nice 10 (14 threads)' or 'SCHED_OTHER nice 0 slice 100 µs (14 threads)' (a
    slice other than the describing process's); several policies are listed by count."""
    names = {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR", os.SCHED_OTHER: "SCHED_OTHER",
             os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_IDLE: "SCHED_IDLE"}
    seen: Counter[str] = Counter()
    try:
        own_us = fair_slice_us(0)
    except OSError:
        own_us = None
    for tid in _threads(pid):
        try:
            policy = os.sched_getscheduler(tid)
            if policy in (os.SCHED_FIFO, os.SCHED_RR):
                seen[f"{names[policy]} {os.sched_getparam(tid).sched_priority}"] += 1
            else:
                what = f"{names.get(policy, policy)} nice {os.getpriority(os.PRIO_PROCESS, tid)}"
                custom = _custom_slice_us(tid, own_us)
                seen[what + (f" slice {custom:g} µs" if custom else "")] += 1
        except (ProcessLookupError, PermissionError):
            continue
    if not seen:
        return "gone"
    return ", ".join(f"{what} ({n} threads)" for what, n in seen.most_common())


def _custom_slice_us(tid: int, own_us: float | None) -> float:
    """A thread's slice where it differs from own_us, the one the describing process runs with
    (the kernel's default in the launcher and the tests); else 0."""
    if own_us is None:
        return 0.0
    try:
        got = fair_slice_us(tid)
    except OSError:
        return 0.0
    return got if abs(got - own_us) > 0.5 else 0.0
