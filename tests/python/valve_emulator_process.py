"""The valve-terminal emulator as a process of its own, steered line by line on stdin.

The chain tests inject faults at moments they choose (after the task runs), which
the CLI's time-scheduled --fault cannot do; a process of its own (under SCHED_FIFO
where permitted) keeps the emulator's answers off the test's own GIL. Usage:

    python valve_emulator_process.py PROFILE PORT LCM_URL
    stdin:  {"op": "inject", "kind": "leak", "params": {"valve": 2, "fraction": 0.6}}
            {"op": "clear"}
    stdout: "port N" once listening, then "ok" (or "error: ...") per command.
"""

import json
import sys

from softarm.emulators.valve_terminal import ValveTerminalEmulator


def main() -> int:
    profile, port, url = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    emulator = ValveTerminalEmulator(profile, port=port, valves=10, lcm_url=url).start()
    print(f"port {emulator.port}", flush=True)
    try:
        for line in sys.stdin:
            command = json.loads(line)
            try:
                if command["op"] == "inject":
                    emulator.inject(command["kind"], command.get("duration"), **command.get("params", {}))
                elif command["op"] == "clear":
                    emulator.clear()
                else:
                    raise ValueError(f"unknown op {command['op']!r}")
                print("ok", flush=True)
            except (ValueError, KeyError) as e:
                print(f"error: {e}", flush=True)
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
