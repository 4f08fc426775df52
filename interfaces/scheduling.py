"""Real-time scheduling of a node's threads (Linux SCHED_FIFO), and reading it back.

In a real-time run the loop's nodes (plant, estimator, controllers, supervisor) ask for
SCHED_FIFO once they are built: a woken thread then runs at once instead of waiting behind the
recorder or another process's time slice, which keeps the sensor-to-command latency's tail
short. (Lockstep runs stay at normal priority: as fast as they can go, a FIFO loop would leave
other processes, the recorder among them, little of the machine.)
The kernel's real-time throttling (sched_rt_runtime_us, 95 % by default) still leaves time to
everything else. Setting it needs CAP_SYS_NICE or an rtprio limit (``ulimit -r``); without
either, the node says so and runs at normal priority.
"""
from __future__ import annotations

import os
import resource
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


def describe(pid: int | str = "self") -> str:
    """How the process's threads are scheduled, e.g. 'SCHED_FIFO 20 (14 threads)' or
    'SCHED_OTHER nice 10 (14 threads)'; several policies are listed by count."""
    names = {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR", os.SCHED_OTHER: "SCHED_OTHER",
             os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_IDLE: "SCHED_IDLE"}
    seen: Counter[str] = Counter()
    for tid in _threads(pid):
        try:
            policy = os.sched_getscheduler(tid)
            if policy in (os.SCHED_FIFO, os.SCHED_RR):
                seen[f"{names[policy]} {os.sched_getparam(tid).sched_priority}"] += 1
            else:
                seen[f"{names.get(policy, policy)} nice "
                     f"{os.getpriority(os.PRIO_PROCESS, tid)}"] += 1
        except (ProcessLookupError, PermissionError):
            continue
    if not seen:
        return "gone"
    return ", ".join(f"{what} ({n} threads)" for what, n in seen.most_common())
