"""From a Record to what the fit compares against, with the checks that make
a record unfit for identification a clear error.

The mocap frames go through the core's MocapEstimator (projection onto the
robot plane, q_i = wrap(θ_i − θ_{i−1}) unwrapped, the validation of SPEC 3);
its measured (unfiltered) q of every accepted frame is the measurement, with
the absolute in-plane angles θ_k − θ_0 = Σ_{j≤k} q_j, whose mocap noise is
white, and the in-plane positions of frames 1..n. Frames lie on the rig's
grid t_0 + k h (dropouts leave gaps); the valve commands, re-timed to t_0,
are the input schedule held row to row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np

import softarm
from softarm.identify.arm import PLANES, Arm
from softarm.identify.errors import IdentificationError
from softarm.identify.record import Record

__all__ = ["Measurements", "measure", "noise_sigma"]

MIN_FRAMES = 250           # ~1 s at 250 Hz: below, nothing is identifiable
MIN_EXCITATION_KPA = 2.0   # differential-pressure range that counts as excited
MAX_CONTACT_FRACTION = 0.001  # of the sensor's samples; its false alarms are ~1e-5
# A complete record has mocap up to its last command change (less the rig's
# latency and a few dropped frames): a change or a PRESSURE task later than
# the last frame by more than this is a log that ends before its schedule.
END_MARGIN = 0.05          # [s]


@dataclass
class Measurements:
    arm: Arm
    source: str
    t0_utime: int          # time origin of the grid (the first frame used)
    period: float          # mocap period h [s]
    index: np.ndarray      # (F,) grid index k of each used frame
    q: np.ndarray          # (F, n) measured q [rad]
    angles: np.ndarray     # (F, n) θ_k − θ_0 of frames 1..n [rad]
    positions: np.ndarray  # (F, n, 2) in-plane positions of frames 1..n [m]
    schedule: np.ndarray   # (rows, 1 + 2n) valve commands from t_0 [s, kPa], row 0 at 0
    angle_noise: float     # σ estimates from the data [rad], [m]
    position_noise: float
    frames_in_log: int
    frames_rejected: int   # by the estimator (untracked bodies, ...) or before the first command

    @property
    def n(self) -> int:
        return self.arm.n

    @property
    def duration(self) -> float:
        return float(self.index[-1]) * self.period

    @property
    def grid_size(self) -> int:
        return int(self.index[-1]) + 1

    def differential_pressures(self) -> np.ndarray:
        """(rows, n) commanded Δp_i = p_ia − p_ib of the schedule rows."""
        return self.schedule[:, 1::2] - self.schedule[:, 2::2]


def noise_sigma(series: np.ndarray, index: np.ndarray) -> float:
    """σ of white noise on a smooth signal sampled on a grid: from third
    differences over runs of consecutive samples (the signal's own third
    difference is negligible at mocap rate), robustly (median absolute
    value; var(Δ³ e) = 20 σ² for white e)."""
    x = series.reshape(len(index), -1)
    ok = (index[3:] - index[:-3]) == 3
    d3 = (x[3:] - 3 * x[2:-1] + 3 * x[1:-2] - x[:-3])[ok]
    if d3.size == 0:
        return float("nan")
    return float(1.482602218505602 * np.median(np.abs(d3)) / np.sqrt(20.0))


def _segments(ids: List[int]) -> str:
    return ", ".join(str(i + 1) for i in ids)


def _check_schedule_covered(record: Record, t0: int, last: int, period: float) -> None:
    """A log that ends before the pulse schedule it contains (the recorder
    stopped or the file was cut at an event boundary while commands went on):
    valve-command changes or PRESSURE tasks after the last mocap frame."""
    margin = max(END_MARGIN, 3 * period) * 1e6
    p = record.command_pressures
    changed = np.concatenate([[False], np.any(p[1:] != p[:-1], axis=1)])
    late_commands = record.command_utime[changed & (record.command_utime > last + margin)]
    late_tasks = record.pressure_task_utime[record.pressure_task_utime > last + margin]
    if late_commands.size == 0 and late_tasks.size == 0:
        return
    what, until = [], []
    if late_commands.size:
        what.append(f"{late_commands.size} valve-command changes")
        until.append(int(late_commands.max()))
    if late_tasks.size:
        what.append(f"{late_tasks.size} PRESSURE tasks")
        until.append(int(late_tasks.max()))
    raise IdentificationError(
        f"{record.source}: truncated log: it ends before the pulse schedule it contains (the last "
        f"usable mocap frame is at {(last - t0) * 1e-6:.3f} s, but {' and '.join(what)} follow up "
        f"to {(max(until) - t0) * 1e-6:.3f} s): the recorder stopped or the file was cut early; "
        "record again or identify a complete copy")


def measure(record: Record, arm: Arm) -> Measurements:
    n = arm.n
    src = record.source
    if record.chambers != 2 * n:
        raise IdentificationError(
            f"{src}: the log is of a {record.chambers // 2}-segment arm ({record.chambers} chambers "
            f"per valve command) but {arm.config_path} describes {n} segments: the wrong arm or "
            "the wrong --config")
    wanted = [i for i in arm.body_ids if i >= 0]
    have = set(int(i) for i in record.mocap_body_ids)
    missing = [i for i in wanted if i not in have]
    if missing:
        raise IdentificationError(
            f"{src}: mocap has bodies {sorted(have)} but the arm's frames are bodies {wanted} "
            f"(missing {missing}): the wrong arm, or give --body-ids")
    extra = sorted(have - set(wanted))
    if extra and max(extra) > max(wanted):
        # A longer arm's rig: bodies beyond the last frame would be its further segments.
        raise IdentificationError(
            f"{src}: mocap tracks bodies {sorted(have)}, beyond the {n}-segment arm's {wanted}: "
            "the wrong arm, or give --body-ids")

    c0, c1 = int(record.command_utime[0]), int(record.command_utime[-1])
    m0, m1 = int(record.mocap_utime[0]), int(record.mocap_utime[-1])
    if c0 >= m1 or c1 < m0:
        raise IdentificationError(
            f"{src}: the valve commands (utime {c0}..{c1}) and the mocap frames ({m0}..{m1}) do "
            "not overlap: not on one clock (a wall-clock run of separately started processes?); "
            "record in sim or offline mode")

    try:
        estimator = softarm.MocapEstimator(n, arm.body_ids, base_pose=arm.base, plane=arm.plane)
    except ValueError as e:  # e.g. a repeated id: the estimator names the field
        raise IdentificationError(f"--body-ids {arm.body_ids}: {e}") from None
    first_command = int(record.command_utime[0])
    ids = record.mocap_body_ids.astype(np.int64)
    pos_cols = [int(np.flatnonzero(record.mocap_body_ids == i)[0]) for i in arm.body_ids[1:]]
    axes = PLANES[arm.plane]
    used, qs = [], []
    for f in range(len(record.mocap_utime)):
        u = int(record.mocap_utime[f])
        positions = np.nan_to_num(record.mocap_positions[f])  # absent bodies are untracked anyway
        orientations = np.where(np.isnan(record.mocap_orientations[f]), 0.0,
                                record.mocap_orientations[f])
        orientations[~record.mocap_tracked[f], 0] = 1.0
        if estimator.ingest(u, ids, positions, orientations, record.mocap_tracked[f]) \
                and u >= first_command:
            used.append(f)
            qs.append(estimator.measured_q)
    if len(used) < MIN_FRAMES:
        raise IdentificationError(
            f"{src}: only {len(used)} usable mocap frames after the first valve command "
            f"({len(record.mocap_utime)} in the log, {estimator.rejected_total} rejected by the "
            f"estimator: {estimator.rejection_counts()}); at least {MIN_FRAMES} are needed")
    used_arr = np.array(used)
    utime = record.mocap_utime[used_arr].astype(np.int64)
    q = np.array(qs)

    # The rig's grid: h from the median spacing, each frame's index, h refined
    # by least squares over the whole record; a jittery clock is refused.
    spacing = np.diff(utime)
    h0 = float(np.median(spacing))
    k = np.round((utime - utime[0]) / h0).astype(np.int64)
    if np.any(np.diff(k) <= 0):
        raise IdentificationError(f"{src}: mocap frames closer than the rig's period ({h0:.0f} us)")
    h_us = float(np.dot(k, utime - utime[0]) / np.dot(k, k))
    off = np.abs(utime - utime[0] - k * h_us)
    if off.max() > 0.05 * h_us:
        raise IdentificationError(
            f"{src}: mocap frames are not periodic (up to {off.max():.0f} us off a {h_us:.0f} us "
            "grid): the fit needs the rig's capture times")
    period = h_us * 1e-6

    # Valve commands from t_0: the one in force at t_0 becomes row 0, later
    # ones keep their times; repeated rows (a daemon sends one every tick) go.
    t0 = int(utime[0])
    last = int(utime[-1])
    times = (record.command_utime - t0) * 1e-6
    in_force = int(np.searchsorted(record.command_utime, t0, side="right")) - 1
    rows = [np.concatenate([[0.0], record.command_pressures[in_force]])]
    for c in range(in_force + 1, len(times)):
        if record.command_utime[c] > last:
            break
        if np.array_equal(record.command_pressures[c], rows[-1][1:]):
            continue
        if times[c] <= rows[-1][0]:
            rows[-1] = np.concatenate([[rows[-1][0]], record.command_pressures[c]])
        else:
            rows.append(np.concatenate([[times[c]], record.command_pressures[c]]))
    schedule = np.array(rows)
    _check_schedule_covered(record, t0, last, period)
    if not np.all(np.isfinite(schedule)):
        raise IdentificationError(f"{src}: non-finite valve commands in the record")

    dp = schedule[:, 1::2] - schedule[:, 2::2]
    spread = dp.max(axis=0) - dp.min(axis=0)
    flat = [i for i in range(n) if spread[i] < MIN_EXCITATION_KPA]
    if len(flat) == n:
        raise IdentificationError(
            f"{src}: no excitation: the differential chamber pressures are constant over the "
            f"record (ranges {np.array2string(spread, precision=2)} kPa < {MIN_EXCITATION_KPA} kPa); "
            "record a pulse train (softarm identify --excite) and identify that")
    if flat:
        raise IdentificationError(
            f"{src}: segment(s) {_segments(flat)} not excited: their differential pressure stays "
            f"within {MIN_EXCITATION_KPA} kPa over the record; every segment needs pulses")

    window = (record.contact_utime >= t0) & (record.contact_utime <= last)
    if window.any():
        fraction = float(np.mean(record.contact_in_contact[window]))
        if fraction > MAX_CONTACT_FRACTION:
            raise IdentificationError(
                f"{src}: the contact sensor reports contact in {100 * fraction:.1f}% of the record: "
                "the arm touched something, and the free-arm model cannot fit that; identify "
                "in free space")

    angles = np.cumsum(q, axis=1)
    positions = record.mocap_positions[used_arr][:, pos_cols][:, :, list(axes)]
    angle_noise = noise_sigma(angles, k)
    position_noise = noise_sigma(positions, k)
    moved = np.ptp(q, axis=0)
    still = [i for i in range(n) if moved[i] < 20 * angle_noise]
    if still:
        raise IdentificationError(
            f"{src}: segment(s) {_segments(still)} hardly moved (range of q "
            f"{np.array2string(moved[still], precision=4)} rad, mocap noise ≈ {angle_noise:.1e} rad) "
            "although their pressures changed: are the valves connected?")
    return Measurements(arm=arm, source=src, t0_utime=t0, period=period, index=k, q=q,
                        angles=angles, positions=positions, schedule=schedule,
                        angle_noise=angle_noise, position_noise=position_noise,
                        frames_in_log=len(record.mocap_utime),
                        frames_rejected=len(record.mocap_utime) - len(used))
