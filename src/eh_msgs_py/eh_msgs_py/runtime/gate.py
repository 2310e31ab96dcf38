"""The lockstep start: a node's first step waits until its publishers have their subscribers."""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.publisher import Publisher


class SubscriberGate:
    """Lockstep start: wait until each publisher has its subscribers, then a settle time.

    ``get_subscription_count()`` only shows the publisher's side of the
    match; the settle time gives the subscribers' side time to match this
    writer too, so the first sample is not lost on the way to a recorder.
    """

    WAIT = "wait"
    OPEN = "open"
    TIMED_OUT = "timed out"

    def __init__(self, required: Sequence[tuple[Publisher, int]], settle_s: float, timeout_s: float) -> None:
        self._required = list(required)
        self._settle = settle_s
        self._timeout = timeout_s
        self._begin = time.monotonic()
        self._matched_at: float | None = None

    def poll(self, logger: RcutilsLogger) -> str:
        """Check the counts once (call from a timer); logs progress, returns WAIT, OPEN or TIMED_OUT."""
        now = time.monotonic()
        missing = [
            f"{pub.topic_name} {pub.get_subscription_count()}/{need}"
            for pub, need in self._required
            if pub.get_subscription_count() < need
        ]
        if missing:
            self._matched_at = None
            if now - self._begin > self._timeout:
                logger.error(
                    f"gave up after {self._timeout:g} s waiting for subscribers: {', '.join(missing)}"
                )
                return self.TIMED_OUT
            logger.info(f"waiting for subscribers: {', '.join(missing)}", throttle_duration_sec=1.0)
            return self.WAIT
        if self._matched_at is None:
            self._matched_at = now
        if now - self._matched_at < self._settle:
            return self.WAIT
        logger.info(f"subscribers matched after {now - self._begin:.2f} s; starting")
        return self.OPEN


__all__ = ["SubscriberGate"]
