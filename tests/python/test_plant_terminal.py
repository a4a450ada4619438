"""softarm-plant coupled to a valve terminal (plant.valves.input: terminal).

The real plant in wall-clock mode, in a private network namespace, fed by a
test publisher of terminal_pressures_t (what the valve-terminal emulator
publishes): plant_state_t must show exactly the pressures the messages gave,
chamber j from valve tubing[j], with no lag of the plant's own; malformed
messages (too few valves, non-finite) are rejected and counted and change
nothing; SOFTARM_VALVE_CMD is not the plant's input then; the lockstep refuses
the coupling (exit 2 naming the key).
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import time

import numpy as np

from softarm.lcmtypes import plant_state_t, terminal_pressures_t, valve_command_t

from lcm_netns import Bus, Processes, find_binary, netns  # noqa: F401 (fixture)

N = 2
TUBING = [5, 0, 7, 2]  # chamber j <- valve TUBING[j]: a subset of 8 valves, out of order
PLANT_STATE, TERMINAL = "SOFTARM_PLANT_STATE", "SOFTARM_TERMINAL_PRESSURES"


def write_config(path, **valves):
    config = {
        "robot": {"segments": N, "lengths": 0.1, "masses": 0.055, "stiffness": 0.48,
                  "damping": 0.039, "actuator_gain": 0.0036},
        "plant": {"period": 0.001, "seed": 1,
                  "valves": {"input": "terminal", "tubing": TUBING, "time_constant": 0.5, **valves},
                  "initial": {"pressures": 50.0}},
    }
    path.write_text(json.dumps(config))  # JSON is YAML
    return path


def terminal(pressures) -> terminal_pressures_t:
    m = terminal_pressures_t()
    m.utime = int(time.time() * 1e6)
    m.pressures = [float(p) for p in pressures]
    m.num_valves = len(m.pressures)
    return m


def test_plant_takes_the_terminal_pressures_through_its_tubing(netns, tmp_path):
    config = write_config(tmp_path / "plant.yaml")
    procs = Processes(tmp_path)
    bus = Bus()
    states = bus.collect(PLANT_STATE, plant_state_t)
    try:
        procs.start("plant", [find_binary("softarm-plant"), "--config", str(config), "--clock", "wall",
                              "--lcm-url", netns])
        assert bus.wait_until(lambda: len(states) > 20, 10.0), procs.describe()
        # Before the first message: the initial pressures.
        assert list(states[-1].pressures) == [50.0] * (2 * N)

        valves = [10.0 + k + 0.125 for k in range(8)]
        expected = [valves[v] for v in TUBING]

        def publish_until(predicate, message, timeout=10.0):
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                bus.publish(TERMINAL, message)
                if bus.wait_until(predicate, 0.02):
                    return True
            return False

        first = len(states)
        assert publish_until(lambda: list(states[-1].pressures) == expected, terminal(valves)), \
            (list(states[-1].pressures), procs.describe())
        # No lag: the first state after the change already carries them in full
        # (a 0.5 s lag would show ~0.2 % of the step after one period), and every
        # state after holds them exactly.
        changed = [s for s in states[first:] if list(s.pressures) != [50.0] * (2 * N)]
        assert changed and all(list(s.pressures) == expected for s in changed)

        # The valve command is not the plant's input in this coupling.
        command = valve_command_t()
        command.utime, command.seq, command.mode = int(time.time() * 1e6), 1, valve_command_t.MODE_PRESSURE
        command.pressures = [90.0] * (2 * N)
        command.num_chambers = 2 * N
        for _ in range(20):
            bus.publish("SOFTARM_VALVE_CMD", command)
        # Malformed terminal messages: valve 7 missing, a NaN (on an unused valve even).
        for _ in range(5):
            bus.publish(TERMINAL, terminal(valves[:7]))
        nan = list(valves)
        nan[1] = math.nan
        for _ in range(5):
            bus.publish(TERMINAL, terminal(nan))
            bus.handle(0.01)
        mark = len(states)
        assert bus.wait_until(lambda: len(states) > mark + 100, 5.0)
        assert all(list(s.pressures) == expected for s in states[mark:])

        # A new good message applies at once again.
        again = [80.0 - k for k in range(8)]
        assert publish_until(lambda: list(states[-1].pressures) == [again[v] for v in TUBING],
                             terminal(again)), procs.describe()
        # The arm moved under the pressures it was given (a differential on both segments).
        assert abs(states[-1].q[0]) > 0.0

        procs.signal("plant", signal.SIGTERM)
        assert procs.wait("plant", 10.0) == 0
        err = procs.stderr("plant")
        assert "SOFTARM_TERMINAL_PRESSURES" in err, err
        summary = err[err.index("SOFTARM_TERMINAL_PRESSURES"):]
        rejected_few = int(summary.split(" rejected with too few valves")[0].rsplit(", ", 1)[1])
        non_finite = int(summary.split(" non-finite")[0].rsplit(", ", 1)[1])
        # Counted on receipt: every one of them (loopback multicast, a 4 MiB buffer).
        assert (rejected_few, non_finite) == (5, 5), err
    finally:
        procs.stop_all()


def test_terminal_input_needs_the_wall_clock(tmp_path):
    config = write_config(tmp_path / "plant.yaml")
    for clock in ("sim", "offline"):
        done = subprocess.run([find_binary("softarm-plant"), "--config", str(config), "--clock", clock],
                              capture_output=True, text=True, timeout=30)
        assert done.returncode == 2, done.stderr
        assert "plant.valves.input" in done.stderr and "--clock wall" in done.stderr, done.stderr


def test_bad_tubing_is_a_config_error_naming_the_key(tmp_path):
    config = write_config(tmp_path / "plant.yaml", tubing=[0, 1, 1, 2])
    done = subprocess.run([find_binary("softarm-plant"), "--config", str(config), "--clock", "wall"],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "plant.valves.tubing[2]" in done.stderr, done.stderr
