"""softarm.client.Client: a running daemon from a script or a notebook.

    from softarm.client import Client
    with Client("udpm://239.255.76.67:7667?ttl=0") as arm:
        arm.curvature(constant=0.2)          # checked, sent, confirmed: returns the Status
        arm.wait_for("TRACKING", timeout=5)
        print(arm.status().q)
        arm.idle()

A background thread handles LCM (SOFTARM_STATUS); the caller's thread builds,
checks and sends tasks and waits on a condition. Every task is

1. built and checked in-process by softarm.client.tasks.TaskBuilder (the
   daemon's Controller from the local config): TaskRejected, nothing sent;
2. stamped on the daemon's clock (wall: CLOCK_REALTIME µs; a sim-clock daemon:
   the newest status's time) with a fresh id, unique in this process
   (µs since the epoch × 1000 + a per-process random start + a counter);
3. confirmed from SOFTARM_STATUS by that id: task_taken_id → the confirming
   Status is returned; task_refused_id → TaskRefused with the daemon's reason.
   A status stamped (on the daemon's clock) `resend_after` seconds after the
   task that shows the daemon has judged no task at all since the send (its
   task channel's accepted + rejected unchanged) means the datagram was lost:
   the task is re-sent, re-stamped, same id (a copy the daemon did see would
   have moved that count, so none is taken twice). No confirmation within
   `timeout`: Timeout, with the last status. post() sends without waiting
   (a PendingTask the LCM thread resolves); send() is post() + result().
"""

from __future__ import annotations

import itertools
import random
import select
import threading
import time
import warnings
from pathlib import Path
from typing import Callable, Iterable, List, Optional, Sequence, Union

from softarm.client.errors import NoDaemon, TaskRefused, Timeout, describe_status
from softarm.client.status import RateMeter, Status
from softarm.client.tasks import TaskBuilder

__all__ = ["Client", "DEFAULT_LCM_URL"]

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"  # SPEC 5; softarm.netns.DEFAULT_LCM_URL

_ids = itertools.count(random.randrange(1000))


def fresh_task_id() -> int:
    """Unique in this process, increasing, and unlikely to be any other sender's."""
    return int(time.time() * 1e6) * 1000 + next(_ids) % 1000


class Client:
    """A running softarm-controller on `url`.

    config: the controller config the daemon runs (for the in-process check and
    the arm's size and p_bias; default softarm.client.tasks.default_config()),
    loaded when the first task is built; or a TaskBuilder already made from it. timeout: the default for waiting for
    a status, a confirmation or a state [s]. resend_after: how long a status may
    show no task judged before the task is re-sent [s]. task_channel: where
    tasks go (default <prefix>TASK).
    """

    def __init__(self, url: str = DEFAULT_LCM_URL, config: Union[str, Path, TaskBuilder, None] = None,
                 timeout: float = 3.0, channel_prefix: str = "SOFTARM_", resend_after: float = 0.25,
                 rate_window: float = 1.0, task_channel: Optional[str] = None):
        import lcm

        self.url = url
        self.timeout = float(timeout)
        self.resend_after = float(resend_after)
        self.status_channel = channel_prefix + "STATUS"
        self.task_channel = task_channel or channel_prefix + "TASK"
        self._config = None if isinstance(config, TaskBuilder) else config
        self._builder: Optional[TaskBuilder] = config if isinstance(config, TaskBuilder) else None
        try:
            self._lcm = lcm.LCM(url)
        except (RuntimeError, OSError, ValueError) as e:
            raise ValueError(f"cannot open the LCM URL {url!r}: {e}") from None
        self._lock = threading.RLock()       # the LCM object: handle() and publish() (also from handlers)
        self._cond = threading.Condition()   # the statuses
        self._latest: Optional[Status] = None
        self._count = 0
        self._meter = RateMeter(rate_window)
        self._listeners: List[Callable[[Status], None]] = []
        self._pending: List[PendingTask] = []
        self._subscription = self._lcm.subscribe(self.status_channel, self._on_status)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="softarm-client-lcm", daemon=True)
        self._thread.start()
        self.resends = 0  # datagrams re-sent for lost tasks, over this client's life

    # -- life ------------------------------------------------------------------------------
    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._lcm is None:
            return
        self._stop.set()
        self._thread.join(timeout=2.0)
        with self._lock:
            self._lcm.unsubscribe(self._subscription)
            self._lcm = None

    def _run(self) -> None:
        fd = self._lcm.fileno()
        while not self._stop.is_set():
            if select.select([fd], [], [], 0.05)[0]:
                with self._lock:
                    if self._lcm is None:
                        return
                    self._lcm.handle()

    def _on_status(self, _channel: str, data: bytes) -> None:
        from softarm.controller_status_t import controller_status_t

        try:
            message = controller_status_t.decode(data)
        except ValueError:
            return  # not a status of ours (lcm-spy would show the fingerprint)
        with self._cond:
            status = self._meter.add(Status.from_message(message, time.monotonic()))
            self._latest = status
            self._count += 1
            listeners = list(self._listeners)
        try:
            self._track(status)
        finally:
            with self._cond:
                self._cond.notify_all()
        for listener in listeners:
            try:
                listener(status)
            except Exception as e:  # noqa: BLE001 (a caller's bug must not stop the LCM thread)
                warnings.warn(f"softarm.client: a status listener raised {type(e).__name__}: {e}")

    # -- statuses --------------------------------------------------------------------------
    @property
    def latest(self) -> Optional[Status]:
        """The newest status received (None before the first), without waiting."""
        with self._cond:
            return self._latest

    def add_listener(self, listener: Callable[[Status], None]) -> None:
        """listener(status) for every status, called on the LCM thread (keep it short)."""
        with self._cond:
            self._listeners.append(listener)

    def status(self, timeout: Optional[float] = None) -> Status:
        """A status received after this call (NoDaemon if none within the timeout)."""
        with self._cond:
            seen = self._count
        return self._next_status(seen, timeout)

    def _next_status(self, after_count: int, timeout: Optional[float]) -> Status:
        timeout = self.timeout if timeout is None else timeout
        end = time.monotonic() + timeout
        with self._cond:
            while self._count <= after_count:
                remaining = end - time.monotonic()
                if remaining <= 0:
                    if self._latest is None:
                        raise NoDaemon(self.url, timeout, self.status_channel)
                    raise Timeout(f"no new status on {self.url} within {timeout:g} s "
                                  f"(the last: {describe_status(self._latest)})", self._latest)
                self._cond.wait(remaining)
            return self._latest

    def wait_for(self, state: Union[str, Iterable[str], Callable[[Status], bool]],
                 timeout: Optional[float] = None) -> Status:
        """The first status (from now on) in `state` (a name such as "ARRIVED", several
        names, or a predicate on Status). Timeout with the last status otherwise."""
        if callable(state):
            predicate, wanted = state, getattr(state, "__name__", "the condition")
        else:
            names = {state} if isinstance(state, str) else set(state)
            predicate, wanted = (lambda s: s.state in names), " or ".join(sorted(names))
        timeout = self.timeout if timeout is None else timeout
        end = time.monotonic() + timeout
        with self._cond:
            seen = self._count
        while True:
            try:
                status = self._next_status(seen, max(end - time.monotonic(), 0.0))
            except NoDaemon:
                raise
            except Timeout as e:
                raise Timeout(f"not {wanted} within {timeout:g} s (the last status: "
                              f"{describe_status(e.status)})", e.status) from None
            with self._cond:
                seen = self._count
            if predicate(status):
                return status

    # -- tasks -----------------------------------------------------------------------------
    @property
    def builder(self) -> TaskBuilder:
        if self._builder is None:
            self._builder = TaskBuilder(self._config)
        return self._builder

    def curvature(self, constant=None, cosine=None, samples=None, integral: bool = True,
                  timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.curvature(constant, cosine, samples, integral), timeout)

    def impedance(self, x0: Optional[Sequence[float]] = None, xt: Optional[Sequence[float]] = None,
                  surface: str = "", integral: bool = True, timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.impedance(x0, xt, surface, integral), timeout)

    def pressure(self, segment: Optional[int] = None, delta: Optional[float] = None,
                 pressures: Optional[Sequence[float]] = None, timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.pressure(segment, delta, pressures), timeout)

    def hold(self, timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.simple("hold"), timeout)

    def idle(self, timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.simple("idle"), timeout)

    def reset_fault(self, timeout: Optional[float] = None) -> Status:
        return self.send(self.builder.simple("reset_fault"), timeout)

    def send(self, message, timeout: Optional[float] = None, task_id: Optional[int] = None) -> Status:
        """Sends a built task_command_t (given a fresh id unless task_id) and waits for the
        daemon's confirmation: the confirming Status, or TaskRefused / Timeout / NoDaemon."""
        timeout = self.timeout if timeout is None else timeout
        end = time.monotonic() + timeout
        pending = self.post(message, task_id, timeout)
        try:
            return pending.result(max(end - time.monotonic(), 0.0), stated=timeout)
        finally:
            self.forget(pending)

    def post(self, message, task_id: Optional[int] = None, timeout: Optional[float] = None) -> "PendingTask":
        """Sends a built task_command_t without waiting: a PendingTask that the LCM thread
        confirms (or re-sends, if lost) as statuses arrive. NoDaemon if no status came yet
        within the timeout (a task is stamped on the daemon's clock)."""
        before = self.latest or self._next_status(0, self.timeout if timeout is None else timeout)
        message.id = fresh_task_id() if task_id is None else task_id
        message.encode()  # a malformed message fails here, in the caller's thread
        pending = PendingTask(self, message, before.handled("task"))
        with self._cond:
            self._pending.append(pending)
        try:
            self._publish_task(message, before)
        except BaseException:
            self.forget(pending)
            raise
        pending.sent_at = time.monotonic()
        return pending

    def forget(self, pending: "PendingTask") -> None:
        """Stops tracking a posted task (send() does it once it has its answer)."""
        with self._cond:
            if pending in self._pending:
                self._pending.remove(pending)

    def _track(self, status: Status) -> None:
        """On the LCM thread, for each status: confirm, refuse or re-send the posted tasks."""
        with self._cond:
            pending = list(self._pending)
        for p in pending:
            if p.done:
                continue
            if status.task_taken_id == p.id:
                p._resolve(status, None)
            elif status.task_refused_id == p.id:
                p._resolve(status, TaskRefused(p.id, status.task_refused_reason, status))
            elif (status.handled("task") == p.judged
                  and status.utime - p.message.utime >= self.resend_after * 1e6):
                # A status made on the daemon's clock resend_after after the stamp, and
                # still no task judged: lost on the way. The same id again.
                self._publish_task(p.message, status)
                p.sent_at = time.monotonic()
                self.resends += 1

    def _publish_task(self, message, status: Status) -> None:
        # The daemon's clock: realtime in wall mode; a sim-clock daemon's newest tick.
        message.utime = status.utime if status.sim_clock else int(time.time() * 1e6)
        data = message.encode()
        with self._lock:
            if self._lcm is None:
                raise RuntimeError("the client is closed")
            self._lcm.publish(self.task_channel, data)


class PendingTask:
    """A posted task: `done` once the daemon's status confirms or refuses its id."""

    def __init__(self, client: Client, message, judged: int):
        self.client = client
        self.message = message
        self.id = message.id
        self.judged = judged       # the daemon's task count before it was sent
        self.sent_at = time.monotonic()
        self.status: Optional[Status] = None
        self.error: Optional[TaskRefused] = None
        self._event = threading.Event()

    @property
    def done(self) -> bool:
        return self._event.is_set()

    @property
    def taken(self) -> bool:
        return self.done and self.error is None

    def _resolve(self, status: Status, error: Optional[TaskRefused]) -> None:
        self.status, self.error = status, error
        self._event.set()

    def result(self, timeout: Optional[float] = None, stated: Optional[float] = None) -> Status:
        """The confirming Status; TaskRefused with the daemon's reason; Timeout with the last
        status. stated: the timeout the message names (default `timeout`)."""
        timeout = self.client.timeout if timeout is None else timeout
        if not self._event.wait(timeout):
            timeout = timeout if stated is None else stated
            last = self.client.latest
            ids = "" if last is None else f"; taken id {last.task_taken_id}, refused id {last.task_refused_id}"
            raise Timeout(f"task {self.id} not confirmed within {timeout:g} s (the last status: "
                          f"{describe_status(last)}{ids})", last)
        if self.error is not None:
            raise self.error
        return self.status
