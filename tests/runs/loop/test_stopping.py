"""runs.stopping in one process: which signals stop, with which status, what defers them."""

from __future__ import annotations

import os
import signal
import time

import pytest

from odin_sim.runs import stopping


def _deliver(signum: int) -> None:
    os.kill(os.getpid(), signum)
    time.sleep(0.05)  # the handler runs at the next bytecode of the main thread


@pytest.mark.parametrize(
    ("signum", "status"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)]
)
def test_a_stop_signal_raises_a_keyboard_interrupt_with_128_plus_n(signum, status) -> None:
    before = signal.getsignal(signum)
    with pytest.raises(KeyboardInterrupt) as caught:
        with stopping.handling():
            _deliver(signum)
    assert stopping.exit_status(caught.value) == status
    assert stopping.signal_name(caught.value) == signal.Signals(signum).name
    assert signal.getsignal(signum) is before  # restored


def test_a_second_signal_does_not_cut_the_cleanup_short() -> None:
    cleaned = False
    with pytest.raises(stopping.StopRequested) as caught:
        with stopping.handling():
            try:
                _deliver(signal.SIGTERM)
            finally:
                _deliver(signal.SIGHUP)  # during the cleanup: ignored
                cleaned = True
    assert cleaned and caught.value.signum == signal.SIGTERM


def test_a_signal_inside_deferred_waits_for_its_end() -> None:
    steps = []
    with pytest.raises(stopping.StopRequested) as caught:
        with stopping.handling():
            with stopping.deferred():
                _deliver(signal.SIGTERM)
                steps.append("moved every file")
            steps.append("after")
    assert steps == ["moved every file"] and caught.value.exit_status == 143


def test_plain_ctrl_c_is_130() -> None:
    assert stopping.exit_status(KeyboardInterrupt()) == 130
