"""The run's time axis on the calendar: a start time (UTC) plus each sample's time from
the start. GPX, GeoPackage, GeoJSON and the ROS stamps all count from it."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from ompl_terrain.errors import OmplTerrainError

NS_PER_S = 1_000_000_000


def parse_start_time(text: str | None, option: str = "--start-time") -> datetime:
    """An ISO 8601 time (``2024-05-01T10:00:00Z``, ``2024-05-01T12:00+02:00``; without a
    zone, UTC) as an aware UTC datetime; None: now. Refused, naming ``option``, otherwise."""
    if text is None:
        return datetime.now(UTC)
    try:
        when = datetime.fromisoformat(text.strip())
    except ValueError:
        raise OmplTerrainError(f"{option} expects an ISO 8601 time such as "
                               f"2024-05-01T10:00:00Z, got {text!r}") from None
    return (when if when.tzinfo is not None else when.replace(tzinfo=UTC)).astimezone(UTC)


def epoch_ns(start: datetime) -> int:
    """``start`` (a time with a zone) as integer nanoseconds since the Unix epoch."""
    delta = start - datetime(1970, 1, 1, tzinfo=UTC)
    return (delta.days * 86_400 + delta.seconds) * NS_PER_S + delta.microseconds * 1_000


def stamps_ns(start: datetime, t_s: np.ndarray) -> np.ndarray:
    """``start + t_s`` (s from the start) as int64 nanoseconds since the Unix epoch."""
    return epoch_ns(start) + np.round(np.asarray(t_s, np.float64) * 1e9).astype(np.int64)


def utc_times(start: datetime, t_s: np.ndarray) -> np.ndarray:
    """``start + t_s`` as numpy ``datetime64[ms]`` (UTC; numpy keeps no zone), to the
    nearest millisecond."""
    return ((stamps_ns(start, t_s) + 500_000) // 1_000_000).astype("datetime64[ms]")


def iso_times(start: datetime, t_s: np.ndarray) -> list[str]:
    """``start + t_s`` as ISO 8601 UTC strings to the millisecond, ``...T10:00:01.250Z``."""
    return [f"{s}Z" for s in np.datetime_as_string(utc_times(start, t_s), unit="ms")]
