"""Progress bars (tqdm) without tqdm's monitor thread.

Every tqdm bar, a disabled one too, starts tqdm's monitor: a thread that wakes
every 10 s and takes tqdm's lock. A process forked while it holds it (the
trial workers of ``simulate --workers N``, forked after the feasible sets'
and the run's bars) starts with that lock taken by a thread that does not
exist there, and its first bar waits for it for ever: a trial worker hung in
a futex wait, using no CPU. A process whose other threads run also builds
its feasible sets without worker processes (:mod:`app.feasible.placements`).
The monitor only makes a bar that has not drawn for long draw sooner; the app
does without it.
"""

from __future__ import annotations

from typing import Any


def progress_bar(**kwargs: Any) -> Any:
    """``tqdm(**kwargs)``, with tqdm's monitor thread stopped and never started again."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0
    if tqdm.monitor is not None:  # started by a bar made elsewhere
        tqdm.monitor.exit()
        tqdm.monitor = None
    return tqdm(**kwargs)
