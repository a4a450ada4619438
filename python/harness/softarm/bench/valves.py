"""The valve bridge's section of docs/BENCHMARKS.md (`softarm bench --valves`, issue 12 item 7).

softarm-valves (festo_cpx profile, 10 chambers) against softarm-modbus-bench-server
(libmodbus' own server API, so the figures are the bridge's and not a Python
server's), in a private network namespace. Measured outside both processes,
with kernel timestamps: one AF_PACKET socket on the namespace's loopback with
SO_TIMESTAMPNS sees the LCM datagram of every SOFTARM_VALVE_CMD the benchmark
publishes and every Modbus TCP request the bridge sends. Each command carries
pressures no other command has; its latency is the time from its datagram to
the first FC16 request that carries its words ("command received -> Modbus
write on the wire"). That includes the wait for the bridge's next cycle (up to
one period: the bridge writes on its own grid, SPEC 11), so it is reported at
the configured rate with the period beside it.

Then the rate sweep: the bridge at increasing rates for a few seconds each,
its own missed_cycles counter read from SOFTARM_VALVE_STATE; the highest rate
with none missed is reported.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import select
import socket
import struct
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from softarm.bench import output as bench_output
from softarm.bench.markdown_sections import update_section_file
from softarm.commandline import UsageError, fail

SECTION = "valves"
CHAMBERS = 10
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
LCM_PORT = 7667
_SO_TIMESTAMPNS = 35
_ETH_P_ALL = 0x0003
_PACKET_OUTGOING = 4
_LCM_SHORT_MAGIC = 0x4C433032
RATES = (200.0, 500.0, 1000.0, 2000.0, 4000.0)
BRIDGE_PRIORITY, SERVER_PRIORITY = 80, 70  # SCHED_FIFO where permitted (chrt)


def _fifo_permitted() -> bool:
    import shutil

    return shutil.which("chrt") is not None and subprocess.run(
        ["chrt", "-f", "1", "true"], capture_output=True).returncode == 0


def _fifo(priority: int) -> List[str]:
    return ["chrt", "-f", str(priority)] if _FIFO else []


_FIFO = False


class BenchError(RuntimeError):
    """A problem the user can fix (missing build, no namespace)."""


class Capture:
    """Every packet on `lo` once (the outgoing copy), with its kernel timestamp [ns]."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(_ETH_P_ALL))
        self.sock.bind(("lo", 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16 << 20)
        self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        self.packets: List[Tuple[int, bytes]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        space = socket.CMSG_SPACE(16)
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.1)[0]:
                continue
            data, ancillary, _, address = self.sock.recvmsg(65536, space)
            if address[2] != _PACKET_OUTGOING:
                continue
            for level, kind, payload in ancillary:
                if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS:
                    sec, nsec = struct.unpack("qq", payload[:16])
                    self.packets.append((sec * 1_000_000_000 + nsec, data))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.sock.close()


def _ip_payload(frame: bytes) -> Optional[Tuple[int, int, int, bytes]]:
    """(protocol, source port, destination port, transport payload) of an IPv4 frame on lo."""
    if len(frame) < 14 + 20 or frame[12:14] != b"\x08\x00":
        return None
    ip = frame[14:]
    header = (ip[0] & 0x0F) * 4
    total = struct.unpack(">H", ip[2:4])[0]
    proto = ip[9]
    body = ip[header:total]
    if proto == 17 and len(body) >= 8:
        sport, dport = struct.unpack(">HH", body[:4])
        return proto, sport, dport, body[8:]
    if proto == 6 and len(body) >= 20:
        sport, dport = struct.unpack(">HH", body[:4])
        return proto, sport, dport, body[(body[12] >> 4) * 4:]
    return None


def _words_of(kpa: List[float]) -> Tuple[int, ...]:
    return tuple(int(round(p * 10.0)) for p in kpa)


def _binary(build: Path, name: str) -> str:
    path = build / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise BenchError(f"{path} is not built (cmake --build {build} --target {name})")
    return str(path)


def _config(path: Path, port: int, rate: float) -> Path:
    path.write_text(json.dumps({
        "terminal": {"host": "127.0.0.1", "port": port, "profile": "festo_cpx", "rate": rate,
                     "response_timeout": 0.05},
        "chambers": {"valves": list(range(CHAMBERS))},
        "limits": {"max_pressure": 150.0, "slew_rate": 1e6, "vent_pressure": 50.0},
        "safety": {"command_timeout": 0.5},
        "lcm": {"url": LCM_URL},
    }))
    return path


class _Run:
    """The bench server and the bridge at `rate`, and an LCM bus of the benchmark."""

    def __init__(self, build: Path, workdir: Path, rate: float):
        import lcm

        from softarm.valve_state_t import valve_state_t

        self.server = subprocess.Popen(_fifo(SERVER_PRIORITY) + [_binary(build, "softarm-modbus-bench-server"),
                                                                  "--port", "0"],
                                       stdout=subprocess.PIPE, text=True)
        line = self.server.stdout.readline()
        if not line.strip().isdigit():
            self.server.kill()
            raise BenchError("softarm-modbus-bench-server did not start")
        self.port = int(line)
        cfg = _config(workdir / f"valves_{rate:g}.yaml", self.port, rate)
        self.stderr = open(workdir / f"valves_{rate:g}.stderr", "w+")
        self.bridge = subprocess.Popen(_fifo(BRIDGE_PRIORITY) + [_binary(build, "softarm-valves"), "--config", str(cfg)],
                                       stderr=self.stderr)
        self.lcm = lcm.LCM(LCM_URL)
        self.states: List = []
        self.lcm.subscribe("SOFTARM_VALVE_STATE", lambda _c, d: self.states.append(valve_state_t.decode(d)))

    def handle(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            if select.select([self.lcm.fileno()], [], [], min(left, 0.01))[0]:
                self.lcm.handle()

    def wait_running(self, timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.handle(0.05)
            if self.states and self.states[-1].connection == 2:
                return
            if self.bridge.poll() is not None:
                break
        self.stderr.seek(0)
        raise BenchError(f"softarm-valves did not reach RUNNING: {self.stderr.read()[-500:]}")

    def counters(self) -> Dict[str, int]:
        s = self.states[-1]
        return dict(zip(s.counter_names, s.counter_values))

    def close(self) -> None:
        for p in (self.bridge, self.server):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(5.0)
                except subprocess.TimeoutExpired:
                    p.kill()
        self.stderr.close()


def measure_latency(build: Path, workdir: Path, rate: float, commands: int, send_rate: float) -> Dict:
    from softarm.valve_command_t import valve_command_t

    run = _Run(build, workdir, rate)
    try:
        run.wait_running()
        capture = Capture()
        sent: Dict[Tuple[int, ...], int] = {}
        for k in range(commands):
            m = valve_command_t()
            m.utime, m.seq, m.mode = int(time.time() * 1e6), k, valve_command_t.MODE_CONTROL
            # Pressures no other command has (0.1 kPa steps, k in chambers 0 and 1): the
            # words identify the command.
            m.pressures = [10.0 + 0.1 * (k % 1000), 10.0 + 0.1 * (k // 1000)] + [50.0] * (CHAMBERS - 2)
            m.num_chambers, m.mocap_utime = CHAMBERS, 0
            assert _words_of(m.pressures) not in sent
            sent[_words_of(m.pressures)] = k
            run.lcm.publish("SOFTARM_VALVE_CMD", m.encode())
            run.handle(1.0 / send_rate)
        run.handle(0.2)
        capture.stop()
        counters = run.counters()
    finally:
        run.close()
    command_t: Dict[int, int] = {}
    write_t: Dict[int, int] = {}
    for t, frame in capture.packets:
        parsed = _ip_payload(frame)
        if parsed is None:
            continue
        proto, _sport, dport, body = parsed
        if proto == 17 and dport == LCM_PORT and len(body) > 8 and struct.unpack(">I", body[:4])[0] == _LCM_SHORT_MAGIC:
            end = body.find(b"\0", 8)
            if body[8:end] == b"SOFTARM_VALVE_CMD":
                payload = body[end + 1:]
                seq = struct.unpack(">q", payload[16:24])[0]
                command_t.setdefault(seq, t)
        elif proto == 6 and dport == run.port and len(body) >= 13 + 2 * CHAMBERS and body[7] == 16:
            count = struct.unpack(">H", body[10:12])[0]
            words = struct.unpack(">%dH" % count, body[13:13 + 2 * count])
            k = sent.get(tuple(words))
            if k is not None:
                write_t.setdefault(k, t)
    latencies = np.array([write_t[k] - command_t[k] for k in command_t if k in write_t], dtype=np.int64)
    return {"rate": rate, "sent": commands, "seen": len(command_t), "matched": int(latencies.size),
            "latency_us": latencies / 1e3, "counters": counters}


def sweep_rates(build: Path, workdir: Path, seconds: float) -> List[Dict]:
    results = []
    for rate in RATES:
        run = _Run(build, workdir, rate)
        try:
            run.wait_running()
            before = run.counters()
            run.handle(seconds)
            after = run.counters()
        finally:
            run.close()
        results.append({"rate": rate, "cycles": after["cycles"] - before["cycles"],
                        "missed": after["missed_cycles"] - before["missed_cycles"],
                        "errors": after["write_errors"] + after["read_errors"]})
    return results


def render(lat: Dict, sweep: List[Dict], elapsed: float, quick: bool) -> str:
    us = lat["latency_us"]
    held = [r["rate"] for r in sweep if r["missed"] == 0 and r["errors"] == 0]
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor() or "unknown"
    load = os.getloadavg()
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = "?"
    out = ["## Valve bridge (issue 12)", "",
           f"Generated by `softarm bench --valves{' --quick' if quick else ''}` in {elapsed:.0f} s: "
           f"softarm-valves (festo_cpx, {CHAMBERS} chambers, "
           + (f"SCHED_FIFO {BRIDGE_PRIORITY}; server SCHED_FIFO {SERVER_PRIORITY}" if _FIFO else
              "SCHED_OTHER: SCHED_FIFO not permitted") +
           ") against softarm-modbus-bench-server "
           "(libmodbus server API) in a private network namespace; latency measured outside both with "
           "kernel timestamps (AF_PACKET on lo, SO_TIMESTAMPNS): a SOFTARM_VALVE_CMD datagram -> the first "
           "Modbus FC16 request carrying its words. It includes the wait for the bridge's next cycle "
           "(uniform over one period: the bridge writes on its own grid). Commands are sent at 100 Hz; one "
           "superseded by a newer one before the bridge's next write is never written (newest wins) and "
           "has no latency.", "",
           "| | |", "|---|---|",
           f"| Date | {dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} |",
           f"| CPU | {cpu}, {os.cpu_count()} logical CPUs |",
           f"| Kernel | {platform.system()} {platform.release()} ({platform.machine()}) |",
           f"| Load average (1, 5, 15 min) | {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} |",
           f"| Commit | {commit} (the working tree may differ) |", ""]
    period_us = 1e6 / lat["rate"]
    if us.size:
        out += [f"### Command received -> Modbus write on the wire ({lat['rate']:g} Hz, period {period_us:.0f} us)", "",
                f"{lat['matched']} of {lat['sent']} commands matched to their write "
                f"({lat['seen']} seen on the wire).", "",
                "| p50 | p99 | max | min |", "|---|---|---|---|",
                f"| {np.percentile(us, 50):.0f} us | {np.percentile(us, 99):.0f} us | {us.max():.0f} us | "
                f"{us.min():.0f} us |", ""]
    out += ["### Cycle rate held", "",
            "| rate | cycles | missed | Modbus errors |", "|---|---|---|---|"]
    out += [f"| {r['rate']:g} Hz | {r['cycles']} | {r['missed']} | {r['errors']} |" for r in sweep]
    out += ["", f"**Highest rate held without a missed cycle: {max(held):g} Hz**" if held else
            "**No rate of the sweep was held without missed cycles.**", ""]
    if load[0] >= 1.0:
        out += ["The machine was busy (load average above): the figures are pessimistic for an otherwise "
                "idle lab PC.", ""]
    return "\n".join(out)


def run_report(build_dir: str, output: str, quick: bool) -> str:
    from softarm.netns import NetnsUnavailable, enter_private_netns, leave_netns

    global _FIFO
    _FIFO = _fifo_permitted()
    start = time.monotonic()
    try:
        previous = enter_private_netns()
    except NetnsUnavailable as e:
        raise BenchError(f"no private network namespace: {e}")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            build = Path(build_dir)
            lat = measure_latency(build, Path(tmp), 200.0, 300 if quick else 2000, 100.0)
            sweep = sweep_rates(build, Path(tmp), 2.0 if quick else 5.0)
    finally:
        leave_netns(previous)
    section = render(lat, sweep, time.monotonic() - start, quick)
    update_section_file(output, SECTION, section)
    return section


def run_from_args(args: argparse.Namespace) -> int:
    try:
        section = run_report(args.build_dir, bench_output.resolve(args), args.quick)
    except (BenchError, UsageError) as e:
        return fail(str(e), program="softarm bench --valves")
    print(section)
    return 0
