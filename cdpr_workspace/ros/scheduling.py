"""Real-time scheduling of the node's process (SCHED_FIFO), as a controller's processes are run.

On a machine shared with other work, a normal-priority node waits for the CPU and its answers come late or
not at all. With `realtime_priority` > 0 every thread of the process (DDS threads included; threads started
later inherit it) is scheduled SCHED_FIFO at that priority. Linux's real-time throttling
(/proc/sys/kernel/sched_rt_runtime_us) still leaves the rest of the machine 5 % of each second.
"""

from __future__ import annotations

import os

from ..core.errors import CdprError


def set_realtime(priority: int) -> int:
    """Schedule every thread of this process SCHED_FIFO at `priority` (1..99); returns the threads changed."""
    if not 1 <= priority <= 99:
        raise CdprError(f"realtime_priority must be 0 (off) or 1 to 99; got {priority}")
    param = os.sched_param(priority)
    threads = [int(t) for t in os.listdir("/proc/self/task")]
    try:
        for tid in threads:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
    except PermissionError:
        raise CdprError(f"realtime_priority {priority}: not permitted; run with CAP_SYS_NICE or raise the rtprio "
                        "limit (/etc/security/limits.conf, `ulimit -r`), or set realtime_priority to 0") from None
    return len(threads)
