from console.control.timer import LoopTimer


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_deadlines_are_absolute_and_stats_measure_compute():
    clock = FakeClock()
    timer = LoopTimer(20.0, clock=clock)
    deadlines = []
    for _ in range(10):
        clock.t = timer.next_deadline()
        deadlines.append(clock.t)
        timer.start_tick()
        clock.t += 0.002
        timer.section("read")
        clock.t += 0.003
        timer.section("decide")
        timer.end_tick()
    assert abs((deadlines[-1] - deadlines[0]) - 9 * 0.05) < 1e-9
    stats = timer.stats()
    assert abs(stats.rate_hz - 20.0) < 1e-9
    assert abs(stats.tick_median_ms - 5.0) < 1e-6
    assert abs(stats.sections_median_ms["read"] - 2.0) < 1e-6
    assert abs(stats.sections_p99_ms["decide"] - 3.0) < 1e-6
    assert stats.overruns == 0


def test_overrun_counts_and_reanchors_instead_of_bursting():
    clock = FakeClock()
    timer = LoopTimer(20.0, clock=clock)
    clock.t = timer.next_deadline()
    timer.start_tick()
    clock.t += 0.3  # a 300 ms stall
    timer.end_tick()
    assert timer.overruns == 1
    # Late: the next tick runs at once, and then the schedule re-anchors instead of bursting
    # through the five missed deadlines.
    assert timer.next_deadline() < clock.t
    timer.start_tick()
    timer.end_tick()
    assert timer.next_deadline() > clock.t
