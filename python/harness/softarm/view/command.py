"""`softarm view [LOG | --lcm-url URL] [--save FILE.rrd] [--web]`: a run in Rerun.

LOG (an .lcmlog) is replayed at once onto Rerun's timeline; without LOG the
view follows the bus at --lcm-url until SIGINT/SIGTERM (exit 0; the .rrd of
--save is complete then). Where the recording goes: --save writes an .rrd,
--web serves the web viewer on 127.0.0.1 (a `rerun --serve-web` child bound to
loopback: the viewer's own default is every interface), and with neither the
native viewer is spawned — which needs a display and the `rerun` binary of
rerun-sdk, else one line saying so and exit 2.

The arm is drawn through the model of the controller config: --config, else
the controller.yaml beside LOG (a harness run directory has it), else the
repository's config/controller.yaml. The plant's true shape uses --plant-config
or the plant.yaml beside LOG, else the controller's model.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

__all__ = ["ViewError", "add_arguments", "controller_model", "run_from_args"]


class ViewError(Exception):
    """One line for the user, exit 2."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, nargs="?", default=None,
                   help="a run's .lcmlog to replay (default: live from the bus)")
    p.add_argument("--lcm-url", default=None,
                   help="live: the bus to follow (default udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("--config", type=Path, default=None,
                   help="the controller config of the arm and surfaces (default: controller.yaml beside LOG, "
                        "else config/controller.yaml)")
    p.add_argument("--plant-config", type=Path, default=None,
                   help="the plant config for the true shape (default: plant.yaml beside LOG)")
    p.add_argument("--save", type=Path, default=None, metavar="FILE.rrd", help="write the recording to FILE.rrd")
    p.add_argument("--web", action="store_true",
                   help="serve the Rerun web viewer on 127.0.0.1 (until Ctrl-C)")
    p.add_argument("--web-port", type=int, default=9090, help="--web: HTTP port of the web viewer (default 9090)")
    p.add_argument("--grpc-port", type=int, default=9876,
                   help="--web: port of the viewer's gRPC proxy on 127.0.0.1 (default 9876)")


def controller_model(path: Path):
    """softarm.Model of a controller config: its inline `robot`, or its `robot_file`."""
    import softarm

    doc = _yaml(path, "--config")
    if "robot_file" in doc and "robot" not in doc:
        robot = Path(str(doc["robot_file"]))
        robot = robot if robot.is_absolute() else path.parent / robot
        if not robot.is_file():
            raise ViewError(f"{path}: robot_file: no such file: {robot}")
        return softarm.Model.from_config(str(robot)), doc
    return softarm.Model.from_config(str(path)), doc


def _yaml(path: Path, what: str) -> Dict[str, Any]:
    import yaml

    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ViewError(f"{what} {path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise ViewError(f"{what} {path}: not YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise ViewError(f"{what} {path}: expected a mapping")
    return doc


def _configs(args) -> Tuple[Path, Optional[Path]]:
    from softarm.analysis import _repo_config

    beside = args.log.parent if args.log is not None else None
    config = args.config
    if config is None and beside is not None and (beside / "controller.yaml").is_file():
        config = beside / "controller.yaml"
    config = config or _repo_config("controller.yaml")
    if config is None:
        raise ViewError("no controller config: give --config (the arm's model and surfaces come from it)")
    plant = args.plant_config
    if plant is None and beside is not None and (beside / "plant.yaml").is_file():
        plant = beside / "plant.yaml"
    return config, plant


def _check_output(path: Path) -> None:
    """--save's file must be writable before any work (a long live session lost at the end)."""
    if path.is_dir():
        raise ViewError(f"--save {path}: is a directory")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ViewError(f"--save {path}: no such directory {parent}")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ViewError(f"--save {path}: not writable")


def _viewer_binary() -> str:
    """rerun-sdk's viewer: beside this Python (a virtualenv), else on PATH."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise ViewError("the Rerun viewer binary `rerun` is not installed (pip install rerun-sdk); "
                        "use --save FILE.rrd")
    return found


def _sinks(rr, args) -> Tuple[list, Optional[subprocess.Popen]]:
    """The recording's sinks, and the web viewer child of --web."""
    sinks = []
    child = None
    if args.save is not None:
        sinks.append(rr.FileSink(str(args.save)))
    if args.web:
        viewer = _viewer_binary()
        child = subprocess.Popen([viewer, "--serve-web", "--bind", "127.0.0.1", "--port", str(args.grpc_port),
                                  "--web-viewer-port", str(args.web_port)], stdin=subprocess.DEVNULL)
        _wait_listening(child, args.grpc_port)
        url = f"rerun+http://127.0.0.1:{args.grpc_port}/proxy"
        sinks.append(rr.GrpcSink(url))
        print(f"softarm view: web viewer at http://127.0.0.1:{args.web_port}/?url={url}", flush=True)
    if not sinks:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ViewError("the Rerun viewer needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set; "
                            "use --save FILE.rrd or --web")
        viewer = _viewer_binary()
        rr.spawn(connect=False, executable_path=viewer)
        sinks.append(rr.GrpcSink("rerun+http://127.0.0.1:9876/proxy"))
    return sinks, child


def _wait_listening(child: subprocess.Popen, port: int, timeout: float = 30.0) -> None:
    import socket

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if child.poll() is not None:
            raise ViewError(f"--web: the Rerun web viewer exited ({child.returncode}); is port {port} in use?")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.1)
    child.terminate()
    raise ViewError(f"--web: the Rerun web viewer did not listen on 127.0.0.1:{port} within {timeout:.0f} s")


def run_from_args(args: argparse.Namespace) -> int:
    import rerun as rr

    import softarm
    from softarm.netns import DEFAULT_LCM_URL
    from softarm.view.scene import Scene
    from softarm.view.sources import BusSource, log_events, stopped_by_signal

    child = bus = None
    try:
        if args.log is not None and args.lcm_url is not None:
            raise ViewError("give LOG or --lcm-url, not both")
        if args.log is not None and not args.log.is_file():
            raise ViewError(f"{args.log}: no such log file")
        if args.save is not None:
            _check_output(args.save)
        config, plant_config = _configs(args)
        model, doc = controller_model(config)
        plant_model = softarm.Model.from_config(str(plant_config)) if plant_config is not None else None
        surfaces = doc.get("surfaces") or []
        contact = (doc.get("controller") or {}).get("contact") or {}
        if args.log is None:
            url = args.lcm_url or DEFAULT_LCM_URL
            try:
                bus = BusSource(url)
            except (OSError, RuntimeError) as e:
                raise ViewError(f"--lcm-url {url}: {e}") from None
        rec = rr.RecordingStream("softarm_view")
        sinks, child = _sinks(rr, args)
        rec.set_sinks(*sinks)  # before anything is logged: a sink gets only what follows
        scene = Scene(rec, model, surfaces, contact.get("x_target", [0.0, 0.0]), plant_model=plant_model)
    except (ViewError, softarm.ConfigError, ValueError) as e:
        print(f"softarm view: {e}", file=sys.stderr)
        if bus is not None:
            bus.close()
        if child is not None:
            child.terminate()
            child.wait(timeout=10)
        return 2
    try:
        with stopped_by_signal() as stop:
            if bus is None:
                try:
                    for channel, data in log_events(args.log):
                        scene.event(channel, data)
                except ValueError as e:  # a torn log: what was read is kept
                    print(f"softarm view: {e}", file=sys.stderr)
                _say(scene, args.log)
            else:
                print(f"softarm view: following {bus.url} (Ctrl-C ends)", flush=True)
                try:
                    for channel, data in bus.events(stop):
                        scene.event(channel, data)
                finally:
                    bus.close()
                _say(scene, bus.url)
            rec.flush()
            if child is not None:
                print("softarm view: serving the web viewer (Ctrl-C ends)", flush=True)
                while not stop.requested and child.poll() is None:
                    time.sleep(0.2)
    finally:
        rec.disconnect()  # finalises the .rrd (its footer)
        if child is not None:
            child.terminate()
            child.wait(timeout=10)
    return 0


def _say(scene, source) -> None:
    heard = ", ".join(f"{n} {c}" for c, n in sorted(scene.counts.items())) or "no softarm messages"
    print(f"softarm view: {source}: {heard}", flush=True)
