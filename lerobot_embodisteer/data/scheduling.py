"""Keep the process's CPU scheduling policy across LeRobot's video encoding.

LeRobot encodes dataset videos with SVT-AV1, which, in a process allowed to (root, as in most containers), leaves
the calling thread on real-time FIFO scheduling at priority 99. Everything the process does afterwards, and every
process it starts (an evaluation, a training), would then preempt all normal work on its cores, so the policy is
put back after each encode.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["kept_scheduling"]


@contextmanager
def kept_scheduling() -> Iterator[None]:
    """Run the block, then restore this thread's scheduling policy and priority if the block changed them."""
    if not hasattr(os, "sched_getscheduler"):  # not Linux: nothing to keep
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
            os.sched_setscheduler(0, policy, param)
