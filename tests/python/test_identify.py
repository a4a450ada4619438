"""softarm identify (SPEC 8.3): pulse-train records of plants whose true
parameters are drawn within ±30 % of the nominal arm, identified back.

The references are independent of the code under test: the true values are
the ones written into the plant config the plant simulator ran (the C++
plant, with its default mocap noise, dropouts and occlusions, valve lag and
plane friction); the tracking comparison runs the controller (softarm.
Controller, configured from a controller.yaml whose robot_file is the
identified file) in closed loop around an in-process model of the true arm.
"""

import json
import math
import os
import re
import subprocess

import numpy as np
import pytest

import softarm
from closed_loop_support import SemiImplicitArm, mocap_frame
from softarm.cli import main as cli_main
from softarm.identify import (IdentificationError, identify, pulse_train, read_log,
                              record_from_simulation, write_simulation_log)

N = 5
DT = 1e-3
RECORD = 10.0  # seconds of pulse train per identification


# ---------------------------------------------------------------------------
# plants


def top_level_block(text, key):
    """The lines of one top-level section of a YAML file (from `key:` to the
    next unindented key)."""
    out, inside = [], False
    for line in text.splitlines(keepends=True):
        if line[:1].strip() and not line.startswith("#"):
            inside = line.split(":", 1)[0] == key
        if inside:
            out.append(line)
    assert out, f"no top-level {key}: section"
    return "".join(out)


def yaml_list(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def robot_section(n, lengths, masses, stiffness, damping, gain):
    return (f"robot:\n  segments: {n}\n  lengths: {yaml_list(lengths)}\n"
            f"  masses: {yaml_list(masses)}\n  inertias: {yaml_list(np.zeros(n))}\n"
            f"  stiffness: {yaml_list(stiffness)}\n  damping: {yaml_list(damping)}\n"
            f"  actuator_gain: {yaml_list(gain)}\n  gravity: [0.0, 0.0]\n  base: [0.0, 0.0, 0.0]\n")


@pytest.fixture(scope="module")
def nominal(repo_root):
    return softarm.load_robot_config(str(repo_root / "config" / "robot.yaml"))


@pytest.fixture(scope="module")
def plant_section(repo_root):
    # The `plant` section of config/plant.yaml as it is: its default mocap
    # noise (2e-4 m, 2e-3 rad), dropouts, occlusions, valve lag and friction.
    # Its obstacles are left out: identification runs in free space.
    return top_level_block((repo_root / "config" / "plant.yaml").read_text(), "plant")


def draw_plant(seed, nominal, n=N):
    """True k, d, α and masses within ±30 % of the nominal arm."""
    rng = np.random.default_rng(seed)
    f = lambda: rng.uniform(0.7, 1.3, n)  # noqa: E731
    return dict(lengths=np.full(n, nominal["lengths"][0]), masses=nominal["masses"][0] * f(),
                stiffness=nominal["stiffness"][0] * f(), damping=nominal["damping"][0] * f(),
                actuator_gain=nominal["actuator_gain"][0] * f())


def write_plant(path, truth, plant_section):
    n = len(truth["lengths"])
    path.write_text(robot_section(n, truth["lengths"], truth["masses"], truth["stiffness"],
                                  truth["damping"], truth["actuator_gain"]) + plant_section)
    return path


def write_known(path, truth, nominal):
    """The robot config identify gets: the true lengths and masses (known),
    the nominal stiffness, damping and gain (what the lab had before)."""
    n = len(truth["lengths"])
    path.write_text(robot_section(n, truth["lengths"], truth["masses"],
                                  np.full(n, nominal["stiffness"][0]),
                                  np.full(n, nominal["damping"][0]),
                                  np.full(n, nominal["actuator_gain"][0])))
    return path


def assert_recovered(values, truth):
    k_err = values["stiffness"] / truth["stiffness"] - 1
    d_err = values["damping"] / truth["damping"] - 1
    a_err = values["actuator_gain"] / truth["actuator_gain"] - 1
    print("relative errors [%]: k", np.round(100 * k_err, 2), "d", np.round(100 * d_err, 2),
          "alpha", np.round(100 * a_err, 2))
    assert np.all(np.abs(k_err) < 0.05), k_err
    assert np.all(np.abs(d_err) < 0.10), d_err
    assert np.all(np.abs(a_err) < 0.05), a_err


# ---------------------------------------------------------------------------
# excitation


def test_pulse_train_is_a_valid_distinct_schedule_for_plant_and_daemon(tmp_path, plant_section,
                                                                        nominal):
    train = pulse_train(N, duration=8.0, seed=4, amplitude=60.0, settle=0.5)
    table = train.table
    assert table.shape[1] == 1 + 2 * N
    assert table[0, 0] == 0.0 and np.all(np.diff(table[:, 0]) > 0) and table[-1, 0] < 8.0
    # Around the bias, inside the valve range, |Δp| ≤ amplitude, at rest while settling.
    np.testing.assert_allclose((table[:, 1::2] + table[:, 2::2]) / 2, 50.0, atol=1e-12)
    dp = table[:, 1::2] - table[:, 2::2]
    np.testing.assert_allclose(dp, train.differential, atol=1e-12)
    assert table[:, 1:].min() >= 0.0 and table[:, 1:].max() <= 150.0
    assert np.abs(dp).max() <= 60.0 + 1e-9
    assert np.all(dp[table[:, 0] < 0.5] == 0.0)
    # Every segment pulses both ways, on its own pattern: the time courses of
    # Δp are far from collinear (what makes one record identify all segments).
    grid = np.arange(0.0, 8.0, 0.01)
    held = dp[np.searchsorted(table[:, 0], grid, side="right") - 1]
    assert np.all(held.max(axis=0) > 20.0) and np.all(held.min(axis=0) < -20.0)
    corr = np.corrcoef(held.T)
    assert np.abs(corr[~np.eye(N, dtype=bool)]).max() < 0.5, corr
    # Reproducible from the seed, different for another seed.
    np.testing.assert_array_equal(pulse_train(N, duration=8.0, seed=4, amplitude=60.0).table, table)
    assert not np.array_equal(pulse_train(N, duration=8.0, seed=5, amplitude=60.0).table[:, 1:3],
                              table[:, 1:3])
    # One at a time: only one segment off the bias in any row.
    seq = pulse_train(N, duration=8.0, seed=4, sequential=True)
    assert np.all(np.count_nonzero(seq.differential, axis=1) <= 1)
    assert set(np.flatnonzero(np.any(seq.differential != 0, axis=0))) == set(range(N))

    # The CSV is what the offline plant reads: the same run as the table.
    csv = tmp_path / "pulses.csv"
    train.write_csv(csv)
    config = write_plant(tmp_path / "plant.yaml", draw_plant(1, nominal), plant_section)
    from_csv = softarm.simulate(str(config), str(csv), seed=3)
    from_table = softarm.simulate(str(config), table, 8.0, seed=3)
    assert from_csv.time[-1] == pytest.approx(8.0)
    np.testing.assert_array_equal(from_csv.q, from_table.q)
    np.testing.assert_array_equal(from_csv.mocap_position, from_table.mocap_position)

    # ... and the PRESSURE tasks the daemon takes carry the same rows.
    from softarm.task_command_t import task_command_t
    tasks = train.task_commands(start_utime=5_000_000)
    assert len(tasks) == len(table)
    for msg, row in zip(tasks, table):
        assert msg.mode == task_command_t.MODE_PRESSURE
        assert msg.utime == 5_000_000 + round(row[0] * 1e6)
        assert msg.num_chambers == 2 * N and list(msg.pressures) == list(row[1:])
        assert list(task_command_t.decode(msg.encode()).pressures) == list(row[1:])
    with pytest.raises(ValueError, match="amplitude"):
        pulse_train(N, amplitude=120.0)  # 50 ± 60 leaves [0, 150]


# ---------------------------------------------------------------------------
# the log format


def test_simulation_log_reads_back_as_the_simulation(tmp_path, plant_section, nominal):
    config = write_plant(tmp_path / "plant.yaml", draw_plant(2, nominal), plant_section)
    sim = softarm.simulate(str(config), pulse_train(N, duration=2.0, seed=1).table, 2.0, seed=5)
    assert sim.stats["mocap_dropped"] > 0 and sim.stats["mocap_occluded"] > 0
    log = tmp_path / "run.lcmlog"
    write_simulation_log(sim, log)
    got, want = read_log(log), record_from_simulation(sim)
    for name in ("command_utime", "command_pressures", "mocap_utime", "mocap_body_ids",
                 "mocap_positions", "mocap_orientations", "mocap_tracked", "contact_utime",
                 "contact_in_contact"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)


def plant_binary():
    path = os.environ.get("SOFTARM_PLANT_BIN")
    if path:
        return path
    try:
        from softarm.paths import binary
        return str(binary("softarm-plant"))
    except Exception as e:  # MissingBinary, or no checkout found
        pytest.skip(f"softarm-plant is not built: {e}")


def test_offline_plant_log_is_read_like_the_python_run(tmp_path, plant_section, nominal):
    """`softarm-plant --clock offline --log` and softarm.simulate are the same
    plant run; read_log of the binary's log must give that run's record."""
    binary = plant_binary()
    config = write_plant(tmp_path / "plant.yaml", draw_plant(3, nominal), plant_section)
    train = pulse_train(N, duration=2.0, seed=2)
    csv = tmp_path / "pulses.csv"
    train.write_csv(csv)
    log = tmp_path / "plant.lcmlog"
    done = subprocess.run([binary, "--config", str(config), "--clock", "offline", "--pressures",
                           str(csv), "--log", str(log), "--seed", "9"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    got = read_log(log)
    want = record_from_simulation(softarm.simulate(str(config), str(csv), seed=9))
    np.testing.assert_array_equal(got.command_utime, want.command_utime)
    np.testing.assert_array_equal(got.command_pressures, want.command_pressures)
    np.testing.assert_array_equal(got.mocap_utime, want.mocap_utime)
    np.testing.assert_array_equal(got.mocap_tracked, want.mocap_tracked)
    np.testing.assert_allclose(got.mocap_positions, want.mocap_positions, rtol=0, atol=1e-15)


def test_a_daemon_style_log_measures_like_the_offline_one(tmp_path, plant_section, nominal):
    """A closed-loop log has a command every tick (repeats), frames before the
    first command and another clock origin: the same measurements result."""
    from softarm.identify.arm import Arm
    from softarm.identify.measurement import measure

    truth = draw_plant(4, nominal)
    config = write_plant(tmp_path / "plant.yaml", truth, plant_section)
    sim = softarm.simulate(str(config), pulse_train(N, duration=3.0, seed=1).table, 3.0, seed=2)
    rec = record_from_simulation(sim)
    arm = Arm.from_config(str(write_known(tmp_path / "robot.yaml", truth, nominal)))
    ref = measure(rec, arm)

    # One command per 1 ms tick from 5 ms on, all on a clock with another origin.
    ticks = np.arange(5000, 3_000_000, 1000)
    rows = np.searchsorted(rec.command_utime, ticks, side="right") - 1
    base = 1_700_000_000_000_000
    rec.command_utime, rec.command_pressures = ticks + base, rec.command_pressures[rows]
    rec.mocap_utime = rec.mocap_utime + base
    rec.contact_utime = rec.contact_utime + base
    got = measure(rec, arm)
    # The frames before the first command (0 and 4 ms) are left out: the grid
    # starts at 8 ms, with the command in force then as its row 0.
    assert ref.index[0] == 0 and ref.index[2] == 2
    np.testing.assert_array_equal(got.index, ref.index[2:] - 2)
    np.testing.assert_array_equal(got.q, ref.q[2:])
    expected = ref.schedule.copy()
    expected[:, 0] -= 0.008
    later = expected[:, 0] > 0
    np.testing.assert_allclose(got.schedule[1:], expected[later], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got.schedule[0, 1:], expected[~later][-1, 1:])
    assert got.frames_rejected == ref.frames_rejected + 2
    assert got.period == pytest.approx(0.004, rel=1e-9)


# ---------------------------------------------------------------------------
# identification: recovery, uncertainty, residuals


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, plant_section, nominal):
    """Draw 11: excitation written by `softarm identify --excite`, recorded by
    the plant, identified by `softarm identify LOG --out`."""
    d = tmp_path_factory.mktemp("identify_cli")
    truth = draw_plant(11, nominal)
    plant = write_plant(d / "plant.yaml", truth, plant_section)
    known = write_known(d / "robot.yaml", truth, nominal)
    csv, log, out = d / "pulses.csv", d / "run.lcmlog", d / "robot_identified.yaml"
    assert cli_main(["identify", "--excite", str(csv), "--config", str(known), "--duration",
                     str(RECORD), "--seed", "3"]) == 0
    write_simulation_log(softarm.simulate(str(plant), str(csv), seed=21), log)
    return dict(truth=truth, plant=plant, known=known, log=log, out=out)


def test_cli_identifies_the_drawn_plant_and_writes_a_robot_config(cli_run, capsys):
    assert cli_main(["identify", str(cli_run["log"]), "--config", str(cli_run["known"]),
                     "--out", str(cli_run["out"]), "--quiet"]) == 0
    report = capsys.readouterr().out
    print(report)
    assert "95% interval" in report and "residuals" in report
    got = softarm.load_robot_config(str(cli_run["out"]))
    assert_recovered(got, cli_run["truth"])
    # Lengths and masses copied exactly; the rest of the robot section intact.
    np.testing.assert_array_equal(got["lengths"], cli_run["truth"]["lengths"])
    np.testing.assert_array_equal(got["masses"], cli_run["truth"]["masses"])
    np.testing.assert_array_equal(got["gravity"], [0.0, 0.0])


def test_api_identification_second_draw_with_intervals_and_residuals(tmp_path, plant_section,
                                                                      nominal):
    truth = draw_plant(12, nominal)
    plant = write_plant(tmp_path / "plant.yaml", truth, plant_section)
    known = write_known(tmp_path / "robot.yaml", truth, nominal)
    train = pulse_train(N, duration=RECORD, seed=8)
    sim = softarm.simulate(str(plant), train.table, RECORD, seed=5)
    log = tmp_path / "run.lcmlog"
    write_simulation_log(sim, log)
    result = identify(log, known)
    k, d, a = result.stiffness, result.damping, result.actuator_gain
    assert_recovered(dict(stiffness=k.value, damping=d.value, actuator_gain=a.value), truth)
    # The standard deviations describe the errors: every true value within 4 sd.
    for est, key in ((k, "stiffness"), (d, "damping"), (a, "actuator_gain")):
        z = (est.value - truth[key]) / est.sd
        assert np.all(np.abs(z) < 4.0), (key, z)
        assert np.all((est.lower < est.value) & (est.value < est.upper))
    # The noise estimated from the record is the plant's configured noise, and
    # the fit leaves residuals at that level: nothing systematic is left.
    meas, fit = result.measurements, result.fit
    assert meas.angle_noise == pytest.approx(2e-3, rel=0.05)
    assert meas.position_noise == pytest.approx(2e-4, rel=0.05)
    assert fit.angle_rms == pytest.approx(2e-3, rel=0.05)
    assert fit.position_rms == pytest.approx(2e-4, rel=0.05)
    assert fit.weighted_rms == pytest.approx(1.0, abs=0.03)
    # The plant's friction and valve lag come out as nuisance parameters.
    assert result.viscous_friction.value[0] == pytest.approx(0.02, rel=0.05)
    assert result.valve_time_constant.value[0] == pytest.approx(0.02, rel=0.05)


# ---------------------------------------------------------------------------
# the identified model in the controller


def controller_config(path, robot_file, repo_root):
    text = (repo_root / "config" / "controller.yaml").read_text()
    text, count = re.subn(r"(?m)^robot_file:.*$", f"robot_file: {json.dumps(str(robot_file))}", text)
    assert count == 1
    path.write_text(text)
    return path


def tracking_error(config, truth, use_integral, duration=12.0):
    """E (SPEC 8.1) of softarm.Controller on the paper's cosine, ticked at
    1 kHz around the true arm (noise-free 250 Hz mocap), over the last two of
    four periods."""
    ctrl = softarm.Controller(str(config))
    assert ctrl.period == DT
    plant_model = softarm.Model(truth["lengths"], truth["masses"], truth["stiffness"],
                                truth["damping"])
    arm = SemiImplicitArm(plant_model, DT)
    to_torque = softarm.PressureMapping(truth["actuator_gain"], DT)
    ids = np.arange(1, N + 1)
    ref = softarm.CurvatureReference.cosine(N)
    ctrl.tick(0, mocap_frame(plant_model, arm.q, 0, ids))
    assert ctrl.submit_curvature(0, ref, use_integral) is None
    steps = int(round(duration / DT))
    err = np.empty((steps, N))
    for s in range(1, steps + 1):
        now = s * 1000
        frame = mocap_frame(plant_model, arm.q, now, ids) if s % 4 == 0 else None
        arm.step(to_torque.torque_from_pressures(ctrl.tick(now, frame)))
        err[s - 1] = ref.evaluate(s * DT)[0] - arm.q
    assert ctrl.state == "TRACKING"
    rms = np.sqrt(np.mean(err[-int(round(6.0 / DT)):] ** 2, axis=0))
    return math.sqrt(np.sum(rms**2))


def test_controller_with_the_identified_robot_tracks_better(cli_run, tmp_path, repo_root):
    if not cli_run["out"].exists():
        assert cli_main(["identify", str(cli_run["log"]), "--config", str(cli_run["known"]),
                         "--out", str(cli_run["out"]), "--quiet"]) == 0
    identified = controller_config(tmp_path / "identified.yaml", cli_run["out"], repo_root)
    before = controller_config(tmp_path / "nominal.yaml", cli_run["known"], repo_root)
    # loadControllerConfig takes the identified file as its robot_file.
    np.testing.assert_allclose(softarm.Controller(str(identified)).actuator_gain,
                               softarm.load_robot_config(str(cli_run["out"]))["actuator_gain"])
    for use_integral in (False, True):
        e_nominal = tracking_error(before, cli_run["truth"], use_integral)
        e_identified = tracking_error(identified, cli_run["truth"], use_integral)
        print(f"integral {use_integral}: E nominal {e_nominal:.4f} rad, identified "
              f"{e_identified:.4f} rad")
        assert e_identified < e_nominal


# ---------------------------------------------------------------------------
# records that cannot give a fit


def short_log(tmp_path, plant_section, truth, table, duration, name="run.lcmlog", surfaces=""):
    config = tmp_path / f"{name}.plant.yaml"
    n = len(truth["lengths"])
    config.write_text(robot_section(n, truth["lengths"], truth["masses"], truth["stiffness"],
                                    truth["damping"], truth["actuator_gain"]) + surfaces
                      + plant_section)
    log = tmp_path / name
    write_simulation_log(softarm.simulate(str(config), table, duration, seed=1), log)
    return log


def test_constant_pressures_are_no_excitation(tmp_path, plant_section, nominal):
    truth = draw_plant(5, nominal)
    known = write_known(tmp_path / "robot.yaml", truth, nominal)
    table = np.array([[0.0] + [50.0] * 2 * N, [3.0] + [50.0] * 2 * N])
    log = short_log(tmp_path, plant_section, truth, table, 3.0)
    with pytest.raises(IdentificationError, match="no excitation"):
        identify(log, known)
    # Constant but unequal chamber pressures hold a bend: still no excitation.
    table[:, 1] = 80.0
    log = short_log(tmp_path, plant_section, truth, table, 3.0, name="bent.lcmlog")
    with pytest.raises(IdentificationError, match="no excitation"):
        identify(log, known)
    # One segment left out of the pulses is named.
    train = pulse_train(N, duration=3.0, seed=1)
    table = train.table.copy()
    table[:, 5:7] = 50.0  # segment 3 at the bias throughout
    log = short_log(tmp_path, plant_section, truth, table, 3.0, name="partial.lcmlog")
    with pytest.raises(IdentificationError, match=r"segment\(s\) 3 not excited"):
        identify(log, known)


def test_a_log_of_another_arm_is_refused(tmp_path, plant_section, nominal, capsys):
    truth3 = draw_plant(6, nominal, n=3)
    log = short_log(tmp_path, plant_section.replace("body_ids: [-1, 1, 2, 3, 4, 5]",
                                                    "body_ids: [-1, 1, 2, 3]"),
                    truth3, pulse_train(3, duration=3.0, seed=1).table, 3.0)
    known5 = write_known(tmp_path / "robot5.yaml", draw_plant(6, nominal), nominal)
    with pytest.raises(IdentificationError, match="3-segment arm .* describes 5 segments"):
        identify(log, known5)
    # The CLI says so in one line and exits 2, writing nothing.
    out = tmp_path / "never.yaml"
    assert cli_main(["identify", str(log), "--config", str(known5), "--out", str(out),
                     "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "softarm identify: error:" in err and "3-segment arm" in err
    assert not out.exists()
    # The right segment count but mocap bodies the config does not expect.
    known3 = write_known(tmp_path / "robot3.yaml", truth3, nominal)
    with pytest.raises(IdentificationError, match="missing"):
        identify(log, known3, body_ids=[-1, 11, 12, 13])
    # Not a log at all, or a log without the channels.
    with pytest.raises(IdentificationError, match="no such log"):
        identify(tmp_path / "absent.lcmlog", known3)
    with pytest.raises(IdentificationError, match="no OTHER_VALVE_CMD"):
        identify(log, known3, channel_prefix="OTHER_")  # SOFTARM_* only in this log


def test_a_record_with_contact_is_refused(tmp_path, plant_section, nominal):
    truth = draw_plant(7, nominal)
    known = write_known(tmp_path / "robot.yaml", truth, nominal)
    # A wall just above the straight arm: its first pulses bend it into the wall.
    wall = ("surfaces:\n  - name: wall\n    type: line\n    a: [1.0, 0.03]\n    b: [-1.0, 0.03]\n"
            "  - name: floor\n    type: line\n    a: [-1.0, -0.03]\n    b: [1.0, -0.03]\n")
    log = short_log(tmp_path, plant_section, truth, pulse_train(N, duration=3.0, seed=1).table,
                    3.0, surfaces=wall)
    with pytest.raises(IdentificationError, match="reports contact .* touched something"):
        identify(log, known)


def test_a_record_the_model_cannot_explain_is_not_written(tmp_path, plant_section, nominal,
                                                          capsys, monkeypatch):
    """Mocap glitches (one body's angle off by 0.1 rad in 5 % of the frames):
    the fit cannot get down to the noise, and the CLI says so instead of
    writing a robot config from a fit that does not hold."""
    import softarm.identify as identify_package

    truth = draw_plant(8, nominal)
    known = write_known(tmp_path / "robot.yaml", truth, nominal)
    config = write_plant(tmp_path / "plant.yaml", truth, plant_section)
    sim = softarm.simulate(str(config), pulse_train(N, duration=3.0, seed=1).table, 3.0, seed=1)
    rng = np.random.default_rng(0)
    frames = rng.choice(len(sim.mocap_capture_time), len(sim.mocap_capture_time) // 20,
                        replace=False)
    w, z = sim.mocap_orientation[frames, 2, 0].copy(), sim.mocap_orientation[frames, 2, 3].copy()
    c, s = math.cos(0.05), math.sin(0.05)  # a further 0.1 rad about the plane's normal
    sim.mocap_orientation[frames, 2, 0] = c * w - s * z
    sim.mocap_orientation[frames, 2, 3] = c * z + s * w
    log = tmp_path / "glitches.lcmlog"
    write_simulation_log(sim, log)
    result = identify(log, known)
    assert not result.explains_the_record and result.fit.weighted_rms > 2.0
    # The command line on that result (not fitted again): refused, or --force.
    monkeypatch.setattr(identify_package, "identify", lambda *args, **kwargs: result)
    out = tmp_path / "robot_identified.yaml"
    assert cli_main(["identify", str(log), "--config", str(known), "--out", str(out),
                     "--quiet"]) == 3
    captured = capsys.readouterr()
    assert "does not explain the record" in captured.err and "POOR FIT" in captured.out
    assert not out.exists()
    # --force writes it, and the exit code still says it is not a clean result.
    assert cli_main(["identify", str(log), "--config", str(known), "--out", str(out), "--quiet",
                     "--force"]) == 3
    assert "written anyway" in capsys.readouterr().err
    assert softarm.load_robot_config(str(out))["segments"] == N


def test_cli_usage_errors(tmp_path, capsys):
    assert cli_main(["identify"]) == 2
    assert "give a LOG" in capsys.readouterr().err
    assert cli_main(["identify", "x.lcmlog", "--excite", str(tmp_path / "p.csv")]) == 2
    capsys.readouterr()
    assert cli_main(["identify", "--excite", str(tmp_path / "p.csv"), "--segments", "2",
                     "--duration", "4"]) == 0
    lines = [line for line in (tmp_path / "p.csv").read_text().splitlines()
             if line and not line.startswith("#")]
    assert lines[0] == "time,p1a,p1b,p2a,p2b"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert rows.shape[1] == 5 and rows[-1, 0] == 4.0
    np.testing.assert_array_equal(rows[-1, 1:], rows[-2, 1:])  # the last row held to the end
