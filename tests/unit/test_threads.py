"""Thread priorities: the control thread may ask for the real-time class; where it is refused, nothing changes."""

import os
import threading

import pytest

from console.threads import realtime_priority


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux scheduling classes")
def test_realtime_priority_puts_only_the_calling_thread_in_the_fifo_class():
    result = {}

    def body():
        result["granted"] = realtime_priority()
        result["policy"] = os.sched_getscheduler(0)

    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    expected = os.SCHED_FIFO if result["granted"] else os.SCHED_OTHER
    assert isinstance(result["granted"], bool) and result["policy"] == expected
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread is untouched
