"""Thread priorities: the control thread may ask for the real-time class; where it is refused, nothing changes."""

import os
import threading

import pytest

from console.threads import realtime_priority


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux scheduling classes")
def test_realtime_priority_puts_only_the_calling_thread_in_the_fifo_class():
    result = {}
    before = os.sched_getscheduler(0)  # not always SCHED_OTHER: the AV1 encoder of the video export sets it

    def body():
        result["granted"] = realtime_priority()
        result["policy"] = os.sched_getscheduler(0)
        child = threading.Thread(target=lambda: result.setdefault("child", os.sched_getscheduler(0)))
        child.start()
        child.join()

    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    fifo = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
    assert isinstance(result["granted"], bool) and result["policy"] == (fifo if result["granted"] else before)
    if result["granted"]:
        assert result["child"] == os.SCHED_OTHER  # a thread it starts is ordinary: reset on fork
    assert os.sched_getscheduler(0) == before  # the test's own thread is untouched
