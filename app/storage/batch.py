"""Buffered writers (event log, frame recorder): write in batches, survive a database outage.

A batch that cannot be written (StorageError: the database is unreachable or
refused it) stays buffered and is retried with the next flush. Without an
``on_error`` callback the error is raised to the caller; with one, the caller
is told and carries on (an episode in progress should not stop because the
log is down), and at most ``max_backlog`` items wait, the oldest dropped
first and counted in ``dropped``.

``max_age_s`` bounds what a killed process can lose: a batch is also written
once its oldest item has waited that long (checked on every push and by
:meth:`flush_due`, which a caller with a steady beat, e.g. the 30 Hz frames,
calls). ``written`` counts the items in the database.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Generic, TypeVar

from app.errors import InvalidInputError, StorageError

T = TypeVar("T")


class BatchWriter(Generic[T]):
    def __init__(
        self,
        batch_size: int,
        on_error: Callable[[StorageError], None] | None = None,
        max_backlog: int = 100_000,
        max_age_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        if batch_size < 1:
            raise InvalidInputError(f"batch_size must be >= 1; got {batch_size}")
        self.batch_size = batch_size
        self.on_error = on_error
        self.max_backlog = max(max_backlog, batch_size)
        self.dropped = 0
        """Items given up on because the backlog was full."""
        self.written = 0
        """Items written to the database."""
        self.max_age_s = max_age_s
        self.clock = clock
        self._oldest: float | None = None  # when the oldest buffered item came [clock s]
        self._buffer: list[T] = []

    @property
    def pending(self) -> int:
        """Items buffered, not yet in the database."""
        return len(self._buffer)

    def _push(self, item: T) -> None:
        if not self._buffer:
            self._oldest = self.clock()
        self._buffer.append(item)
        if len(self._buffer) > self.max_backlog:
            excess = len(self._buffer) - self.max_backlog
            del self._buffer[:excess]
            self.dropped += excess
        if len(self._buffer) >= self.batch_size:
            self.flush()
        else:
            self.flush_due()

    def flush_due(self) -> None:
        """Write what is buffered if its oldest item has waited ``max_age_s`` or more."""
        limit, oldest = self.max_age_s, self._oldest
        if limit is not None and oldest is not None and self._buffer and self.clock() - oldest >= limit:
            self.flush()

    def flush(self) -> None:
        """Write everything buffered, one transaction per batch."""
        while self._buffer:
            batch = self._buffer[: self.batch_size]
            try:
                written = self._write(batch)
            except StorageError as e:
                self._oldest = self.clock()  # retried after another max_age_s, not on every push
                if self.on_error is None:
                    raise
                self.on_error(e)
                return  # keep it buffered: the next flush retries
            del self._buffer[:written]
            self.written += written
        self._oldest = None

    def close(self) -> None:
        self.flush()

    def _write(self, batch: list[T]) -> int:
        """Store the first items of ``batch`` in one transaction; return how many."""
        raise NotImplementedError
