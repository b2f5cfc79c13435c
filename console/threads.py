"""Thread helpers shared by every layer (imports nothing from the package).

On a loaded 2-core laptop the OS scheduler, not our code, decides abort latency. Threads that
only serve the operator's eyes (UI rendering, the sim camera, episode writing) lower their own
scheduling priority, so the control thread wins the cores when it wakes up. Raising niceness needs
no privileges; where the platform has no per-thread priority this does nothing.
"""

from __future__ import annotations

import os
import threading


def lower_priority(niceness: int = 10) -> None:
    """Make the calling thread yield the CPU to the control loop (Linux: per-thread nice)."""
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + niceness))
    except (AttributeError, OSError):
        pass


def realtime_priority(priority: int = 10) -> bool:
    """Put the calling thread in the FIFO real-time class where the process may (root or CAP_SYS_NICE):
    it then runs as soon as it wakes, ahead of every ordinary thread and process. Threads and processes
    it starts (episode writers, policy workers) are ordinary again (reset on fork): they must not compete
    with it at its own priority. False where not allowed or not on Linux; the thread keeps its priority."""
    try:
        policy = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
        os.sched_setscheduler(0, policy, os.sched_param(priority))  # 0: the calling thread on Linux
        return True
    except (AttributeError, OSError):
        return False
