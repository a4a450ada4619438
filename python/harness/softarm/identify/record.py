"""The data an identification runs on, and the LCM logs it comes from.

Both kinds of log hold the standard channels (SPEC 5): an offline plant log
(`softarm-plant --clock offline --log`, or :func:`write_simulation_log` of a
``softarm.simulate`` run) and a closed-loop harness log (lcm-logger next to
the daemon in PRESSURE task mode). Only what a real rig would also record is
read: <prefix>VALVE_CMD (the pressures sent to the valves, held until the
next command), <prefix>MOCAP (the frames, stamped with their capture time)
and <prefix>CONTACT (to refuse records in which the arm touched something).
The plant's ground truth (PLANT_STATE) is never used. <prefix>TASK (and, in a
sim run, the tasks riding in <prefix>SIM_CLOCK) is read for its PRESSURE tasks only: a closed-loop pulse train's schedule, which a
complete record covers (see measurement.py).

A log is checked for integrity before it is read (:func:`check_log_integrity`):
LCM's reader stops silently at a partial last event and skips damaged bytes
in search of the next event header, so a log torn while it was written (a
full disk, a killed logger, a copy cut short) would otherwise be fitted as if
it were complete. Every event header must follow the previous event exactly
and the last event must end at the end of the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Dict, List, Union

import numpy as np

from softarm.identify.errors import IdentificationError
from softarm.logs import LCM_HEADER, log_framing

__all__ = ["Record", "check_log_integrity", "read_log", "record_from_simulation",
           "write_simulation_log"]

PathLike = Union[str, "os.PathLike[str]"]


def check_log_integrity(path: str) -> int:
    """The number of events of the LCM log at `path`, after checking that it
    is a sequence of whole events (softarm.logs.log_framing): IdentificationError
    naming the byte offset where it is not (a torn last event, or damage in the middle)."""
    try:
        framing = log_framing(path)
    except OSError as e:
        raise IdentificationError(f"{path}: cannot read the log ({e.strerror or e})") from None
    pos, size, events = framing.end, framing.size, framing.events
    if size == 0:
        raise IdentificationError(f"{path}: the log is empty (0 bytes)")
    if framing.fault == "cut_header":
        raise IdentificationError(
            f"{path}: torn log: the last event is cut off in its header "
            f"({framing.header_bytes} of {LCM_HEADER.size} bytes at byte {pos} of {size}, after "
            f"{events} whole events); the file was cut while it was written: record "
            "again or identify a complete copy")
    if framing.fault == "no_header":
        what = "not an LCM log" if events == 0 else "damaged log"
        raise IdentificationError(
            f"{path}: {what}: no event header at byte {pos} of {size} (after "
            f"{events} whole events)")
    if framing.fault == "cut_event":
        raise IdentificationError(
            f"{path}: torn log: the last event (number {framing.event_number}) is cut off after "
            f"{size - pos} of its {framing.event_bytes} bytes (the file ends at byte {size}, "
            f"after {events} whole events); the file was cut while it was written: "
            "record again or identify a complete copy")
    return events


@dataclass
class Record:
    """Valve commands, mocap frames and contact-sensor samples of one run.

    Times are integer microseconds on the log's clock (mocap: capture time).
    command_pressures (C, 2n) [kPa]; mocap_positions (M, B, 3) [m],
    mocap_orientations (M, B, 4) w x y z, mocap_tracked (M, B) (False also
    for a body absent from a frame); contact_in_contact (S,).
    """

    source: str
    command_utime: np.ndarray
    command_pressures: np.ndarray
    mocap_utime: np.ndarray
    mocap_body_ids: np.ndarray
    mocap_positions: np.ndarray
    mocap_orientations: np.ndarray
    mocap_tracked: np.ndarray
    contact_utime: np.ndarray
    contact_in_contact: np.ndarray
    # utimes of the PRESSURE tasks on <prefix>TASK (a closed-loop pulse train's rows)
    pressure_task_utime: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def chambers(self) -> int:
        return self.command_pressures.shape[1]


def _mocap_arrays(frames: List[tuple]) -> Dict[str, np.ndarray]:
    """Frames (utime, [(id, position, orientation, tracked)]) as arrays over the
    union of the body ids, in order of first appearance."""
    ids: List[int] = []
    index: Dict[int, int] = {}
    for _, bodies in frames:
        for b in bodies:
            if b[0] not in index:
                index[b[0]] = len(ids)
                ids.append(b[0])
    m, k = len(frames), len(ids)
    positions = np.full((m, k, 3), np.nan)
    orientations = np.full((m, k, 4), np.nan)
    tracked = np.zeros((m, k), dtype=bool)
    for f, (_, bodies) in enumerate(frames):
        filled = set()
        for body_id, p, q, t in bodies:
            if body_id in filled:
                continue  # a repeated id: the first occurrence counts (as for the estimator)
            filled.add(body_id)
            j = index[body_id]
            positions[f, j], orientations[f, j], tracked[f, j] = p, q, t
    return dict(mocap_utime=np.array([u for u, _ in frames], dtype=np.int64),
                mocap_body_ids=np.array(ids, dtype=np.int32), mocap_positions=positions,
                mocap_orientations=orientations, mocap_tracked=tracked)


def read_log(path: PathLike, channel_prefix: str = "SOFTARM_") -> Record:
    """Reads an LCM log (PyPI `lcm` EventLog, the generated softarm types)."""
    import lcm

    from softarm.contact_sensor_t import contact_sensor_t
    from softarm.mocap_frame_t import mocap_frame_t
    from softarm.logs import clock_tasks
    from softarm.task_command_t import task_command_t
    from softarm.valve_command_t import valve_command_t

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise IdentificationError(f"{path}: no such log file")
    expected_events = check_log_integrity(path)
    mocap_ch, valve_ch, contact_ch, task_ch, clock_ch = (
        channel_prefix + c for c in ("MOCAP", "VALVE_CMD", "CONTACT", "TASK", "SIM_CLOCK"))
    task_utime: List[int] = []
    clock_seqs = set()  # a sim run's tasks ride in its clocks (re-sent clocks carry them again)
    frames: List[tuple] = []
    cmd_utime: List[int] = []
    cmd_p: List[List[float]] = []
    contact_utime: List[int] = []
    contact_flag: List[bool] = []
    seen: Dict[str, int] = {}
    try:
        log = lcm.EventLog(path, "r")
    except (IOError, OSError) as e:
        raise IdentificationError(f"{path}: not a readable LCM log ({e})") from None
    try:
        for event in log:
            seen[event.channel] = seen.get(event.channel, 0) + 1
            try:
                if event.channel == mocap_ch:
                    msg = mocap_frame_t.decode(event.data)
                    frames.append((msg.utime, [(b.id, tuple(b.position), tuple(b.orientation), b.tracked)
                                               for b in msg.bodies]))
                elif event.channel == valve_ch:
                    msg = valve_command_t.decode(event.data)
                    if cmd_p and msg.num_chambers != len(cmd_p[0]):
                        raise IdentificationError(
                            f"{path}: {valve_ch}: a command with {msg.num_chambers} chambers after "
                            f"ones with {len(cmd_p[0])}: not one arm's record")
                    cmd_utime.append(msg.utime)
                    cmd_p.append(list(msg.pressures))
                elif event.channel == contact_ch:
                    msg = contact_sensor_t.decode(event.data)
                    contact_utime.append(msg.utime)
                    contact_flag.append(bool(msg.in_contact))
                elif event.channel == task_ch:
                    msg = task_command_t.decode(event.data)
                    if msg.mode == task_command_t.MODE_PRESSURE:
                        task_utime.append(msg.utime)
                elif event.channel == clock_ch:
                    task_utime.extend(t.utime for t in clock_tasks(event.data, clock_seqs)
                                      if t.mode == task_command_t.MODE_PRESSURE)
            except ValueError as e:
                if isinstance(e, IdentificationError):
                    raise
                raise IdentificationError(f"{path}: event {event.eventnum} on {event.channel}: "
                                          f"cannot decode it ({e})") from None
    except (IOError, OSError) as e:
        raise IdentificationError(f"{path}: not a readable LCM log ({e})") from None
    finally:
        log.close()
    if sum(seen.values()) != expected_events:  # the file changed under us
        raise IdentificationError(f"{path}: read {sum(seen.values())} events of the "
                                  f"{expected_events} the file holds: is it still being written?")
    found = ", ".join(f"{c} ({k})" for c, k in sorted(seen.items())) or "no events at all"
    if not cmd_p:
        raise IdentificationError(f"{path}: no {valve_ch} messages (found: {found}); "
                                  "a different --channel-prefix?")
    if not frames:
        raise IdentificationError(f"{path}: no {mocap_ch} messages (found: {found}); "
                                  "a different --channel-prefix?")
    # Commands in time order (the log is in arrival order); equal utimes keep
    # the later one, as the valves would.
    order = np.argsort(np.array(cmd_utime), kind="stable")
    frames.sort(key=lambda f: f[0])
    return Record(
        source=path,
        command_utime=np.array(cmd_utime, dtype=np.int64)[order],
        command_pressures=np.array(cmd_p, dtype=float)[order],
        contact_utime=np.array(contact_utime, dtype=np.int64),
        contact_in_contact=np.array(contact_flag, dtype=bool),
        pressure_task_utime=np.sort(np.array(task_utime, dtype=np.int64)),
        **_mocap_arrays(frames),
    )


def record_from_simulation(sim, source: str = "<simulation>") -> Record:
    """The Record of a ``softarm.simulate`` run (what its log would hold)."""
    us = lambda t: np.round(np.asarray(t) * 1e6).astype(np.int64)  # noqa: E731
    return Record(
        source=source,
        command_utime=us(sim.command_time),
        command_pressures=np.array(sim.command_pressures, dtype=float),
        mocap_utime=us(sim.mocap_capture_time),
        mocap_body_ids=np.array(sim.mocap_body_ids, dtype=np.int32),
        mocap_positions=np.array(sim.mocap_position, dtype=float),
        mocap_orientations=np.array(sim.mocap_orientation, dtype=float),
        mocap_tracked=np.array(sim.mocap_tracked, dtype=bool),
        contact_utime=us(sim.sensor_time),
        contact_in_contact=np.array(sim.sensor_in_contact, dtype=bool),
    )


def write_simulation_log(sim, path: PathLike, channel_prefix: str = "SOFTARM_") -> None:
    """Writes a ``softarm.simulate`` run as the offline plant's LCM log: the
    same messages `softarm-plant --clock offline --log` writes on VALVE_CMD,
    MOCAP and CONTACT (utime = command / capture / sample time; event
    timestamp = the publish time), in publish-time order."""
    import lcm

    from softarm.contact_sensor_t import contact_sensor_t
    from softarm.mocap_body_t import mocap_body_t
    from softarm.mocap_frame_t import mocap_frame_t
    from softarm.valve_command_t import valve_command_t

    us = lambda t: int(round(float(t) * 1e6))  # noqa: E731
    events = []  # (timestamp, tie-break, channel, data)
    for row, (t, p) in enumerate(zip(sim.command_time, sim.command_pressures)):
        msg = valve_command_t()
        msg.utime, msg.seq, msg.mode = us(t), row, valve_command_t.MODE_PRESSURE
        msg.num_chambers, msg.pressures, msg.mocap_utime = len(p), [float(v) for v in p], 0
        events.append((msg.utime, 0, channel_prefix + "VALVE_CMD", msg.encode()))
    ids = [int(i) for i in sim.mocap_body_ids]
    for f in range(len(sim.mocap_capture_time)):
        msg = mocap_frame_t()
        msg.utime = us(sim.mocap_capture_time[f])
        msg.num_bodies = len(ids)
        bodies = []
        for j, body_id in enumerate(ids):
            b = mocap_body_t()
            b.id = body_id
            b.position = [float(v) for v in sim.mocap_position[f, j]]
            b.orientation = [float(v) for v in sim.mocap_orientation[f, j]]
            b.tracked = bool(sim.mocap_tracked[f, j])
            bodies.append(b)
        msg.bodies = bodies
        events.append((us(sim.mocap_publish_time[f]), 1, channel_prefix + "MOCAP", msg.encode()))
    for s in range(len(sim.sensor_time)):
        msg = contact_sensor_t()
        msg.utime = us(sim.sensor_time[s])
        msg.force = [float(v) for v in sim.sensor_force[s]]
        msg.in_contact = bool(sim.sensor_in_contact[s])
        events.append((us(sim.sensor_publish_time[s]), 2, channel_prefix + "CONTACT", msg.encode()))
    events.sort(key=lambda e: (e[0], e[1]))
    log = lcm.EventLog(os.fspath(path), "w", overwrite=True)
    try:
        for timestamp, _, channel, data in events:
            log.write_event(timestamp, channel, data)
    finally:
        log.close()
