"""What can go wrong talking to a running daemon, as exceptions a script can catch."""

from __future__ import annotations

from typing import Optional

__all__ = ["ClientError", "NoDaemon", "TaskRefused", "TaskRejected", "Timeout"]


class ClientError(RuntimeError):
    """Base of the client's errors."""


class TaskRejected(ClientError, ValueError):
    """The in-process Controller (the daemon's code, built from the local config)
    rejected the task before anything was sent. `reason` is the Controller's."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class TaskRefused(ClientError):
    """The daemon refused the task: `reason` is its task_refused_reason."""

    def __init__(self, task_id: int, reason: str, status=None):
        super().__init__(f"the daemon refused task {task_id}: {reason}")
        self.task_id = task_id
        self.reason = reason
        self.status = status


class Timeout(ClientError, TimeoutError):
    """No confirmation (or no wanted state) in time; `status` is the last status seen
    (None when no daemon reported at all)."""

    def __init__(self, message: str, status=None):
        super().__init__(message)
        self.status = status


class NoDaemon(Timeout):
    """No SOFTARM_STATUS at all within the timeout."""

    def __init__(self, url: str, timeout: float, channel: str = "SOFTARM_STATUS"):
        super().__init__(f"no status from any daemon on {url} within {timeout:g} s (channel {channel})")
        self.url = url


def describe_status(status: Optional[object]) -> str:
    """One line of a Status for error messages (or 'no status')."""
    return "no status" if status is None else status.line()
