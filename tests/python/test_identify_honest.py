"""softarm identify never reports a wrong answer as right (issue 17).

- Calibration: on seeded random arms of our own (k, d, α within ±35 % of the
  nominal arm, masses within ±15 %, the true masses given; 2-5 segments, short
  records; the config's mocap noise or twice it, 1 % or 5 % dropouts) every
  fit converges within its budget and the 95 % intervals cover the true
  values (the values the plant simulator ran with) at least 90 % of the time.
- Residuals correlated over time (mocap noise with a slow component added to
  a record) are detected and widen the intervals.
- A fit stopped by its budget is an explicit non-converged result: exit 4, no
  config written unless --force, and then marked converged: false yet still
  loadable by the C++ robot loader.
- Torn logs (a partial last event) and logs that end before the pulse
  schedule they contain are refused in one line, exit 2.

Records are cheap on purpose (2-5 segments, 5-6 s), simulated by the C++
plant through softarm.simulate; nothing of the identification is mocked.
"""

import math

import numpy as np
import pytest

import softarm
from softarm.cli import main as cli_main
from softarm.identify import (Arm, IdentificationError, identify, pulse_train, read_log,
                              record_from_simulation, write_simulation_log)
from softarm.identify.output_error import simulation_budget

NOMINAL = dict(length=0.1, mass=0.05, stiffness=0.4, damping=0.03, actuator_gain=0.004)
MOCAP_NOISE = (2e-4, 2e-3)  # config/plant.yaml: position [m], angle [rad]


def draw_arm(seed, n):
    """The issue's hidden-arm distribution: k, d, α within ±35 %, masses ±15 %."""
    rng = np.random.default_rng(seed)
    f = lambda spread: rng.uniform(1 - spread, 1 + spread, n)  # noqa: E731
    return dict(lengths=np.full(n, NOMINAL["length"]), masses=NOMINAL["mass"] * f(0.15),
                stiffness=NOMINAL["stiffness"] * f(0.35), damping=NOMINAL["damping"] * f(0.35),
                actuator_gain=NOMINAL["actuator_gain"] * f(0.35))


def plant_config(truth, noise=1.0, dropout=0.01, occlusion=0.002):
    n = len(truth["lengths"])
    return {
        "robot": {"segments": n, "lengths": truth["lengths"].tolist(),
                  "masses": truth["masses"].tolist(), "inertias": [0.0] * n,
                  "stiffness": truth["stiffness"].tolist(), "damping": truth["damping"].tolist(),
                  "actuator_gain": truth["actuator_gain"].tolist(), "gravity": [0.0, 0.0],
                  "base": [0.0, 0.0, 0.0]},
        "plant": {
            "period": 0.001, "seed": 1,
            "valves": {"time_constant": 0.02},
            "friction": {"viscous": 0.02, "coulomb": 0.005},
            "mocap": {"rate": 250.0, "latency": 0.004, "position_noise": MOCAP_NOISE[0] * noise,
                      "angle_noise": MOCAP_NOISE[1] * noise, "dropout": dropout,
                      "occlusion": occlusion, "body_ids": [-1] + list(range(1, n + 1))},
            "contact_sensor": {"rate": 1000.0, "noise": 0.01},
        },
    }


def known_arm(truth):
    """What identify is given: lengths and the true masses; the nominal k, d, α."""
    n = len(truth["lengths"])
    return Arm(config_path="<known>", lengths=truth["lengths"], masses=truth["masses"],
               inertias=np.zeros(n), gravity=np.zeros(2), base=np.zeros(3),
               stiffness=np.full(n, NOMINAL["stiffness"]), damping=np.full(n, NOMINAL["damping"]),
               actuator_gain=np.full(n, NOMINAL["actuator_gain"]),
               body_ids=[-1] + list(range(1, n + 1)))


def robot_yaml(path, truth):
    n = len(truth["lengths"])
    lst = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
    path.write_text(f"robot:\n  segments: {n}\n  lengths: {lst(truth['lengths'])}\n"
                    f"  masses: {lst(truth['masses'])}\n  stiffness: {NOMINAL['stiffness']}\n"
                    f"  damping: {NOMINAL['damping']}\n  actuator_gain: {NOMINAL['actuator_gain']}\n")
    return path


def simulate(truth, duration, train_seed, sim_seed, **mocap):
    n = len(truth["lengths"])
    train = pulse_train(n, duration=duration, seed=train_seed)
    return softarm.simulate(plant_config(truth, **mocap), train.table, duration, seed=sim_seed)


# ---------------------------------------------------------------------------
# calibration on random arms

# (arm seed, segments, record [s], mocap noise factor, dropout fraction)
ARMS = [
    (202, 5, 5.0, 2.0, 0.05),  # the hard case: doubled noise and 5 % dropouts
    (203, 3, 5.0, 2.0, 0.01),
    (204, 3, 5.0, 1.0, 0.05),
    (205, 3, 5.0, 2.0, 0.05),
    (206, 3, 5.0, 1.0, 0.01),
    (207, 2, 4.0, 2.0, 0.05),
    (208, 2, 4.0, 1.0, 0.05),
    (209, 2, 4.0, 2.0, 0.05),
    (210, 2, 4.0, 2.0, 0.01),
    (211, 2, 4.0, 1.0, 0.01),
    (212, 2, 4.0, 2.0, 0.05),
]


def test_random_arms_converge_within_budget_and_intervals_cover_the_truth():
    covered = total = 0
    worst_z = 0.0
    lines = []
    for seed, n, duration, noise, dropout in ARMS:
        truth = draw_arm(seed, n)
        sim = simulate(truth, duration, train_seed=seed, sim_seed=seed + 1000, noise=noise,
                       dropout=dropout)
        result = identify(record_from_simulation(sim, f"arm {seed}"), known_arm(truth))
        fit = result.fit
        assert result.converged, (seed, fit.stop_reason, fit.search_simulations, fit.budget)
        assert fit.search_simulations <= fit.budget == simulation_budget(n)
        assert result.explains_the_record, (seed, fit.weighted_rms)
        for key, est in (("stiffness", result.stiffness), ("damping", result.damping),
                         ("actuator_gain", result.actuator_gain)):
            inside = (est.lower <= truth[key]) & (truth[key] <= est.upper)
            covered += int(inside.sum())
            total += n
            z = np.log(est.value / truth[key]) / (est.sd / est.value)
            worst_z = max(worst_z, float(np.max(np.abs(z))))
            lines.append(f"arm {seed} n={n} noise x{noise} dropout {dropout:.0%} {key}: "
                         f"err % {np.round(100 * (est.value / truth[key] - 1), 2)} "
                         f"z {np.round(z, 2)}")
        lines.append(f"arm {seed}: {fit.search_simulations}/{fit.budget} simulations, "
                     f"wrms {fit.weighted_rms:.3f}, whiteness p {fit.whiteness.p_value:.3g}")
    print("\n".join(lines))
    print(f"coverage of the 95% intervals: {covered}/{total}, largest |z| {worst_z:.2f}")
    assert len(ARMS) >= 10 and total >= 80
    assert covered >= 0.9 * total, (covered, total)
    # No confident wrong answer: nothing far outside its interval.
    assert worst_z < 4.0


# ---------------------------------------------------------------------------
# residuals correlated over time


def test_correlated_mocap_noise_is_detected_and_widens_the_intervals():
    """White mocap noise plus a slow AR(1) component (ρ = 0.95 per frame,
    half the white level) on every body: the residuals are correlated, the
    report says so, and the intervals widen beyond the white-noise ones."""
    truth = draw_arm(301, 3)
    sim = simulate(truth, 6.0, train_seed=7, sim_seed=8, noise=1.0, dropout=0.01)
    record = record_from_simulation(sim, "correlated")
    rng = np.random.default_rng(5)
    frames, bodies = record.mocap_positions.shape[:2]

    def ar1(scale, shape):
        e = rng.normal(0.0, scale * math.sqrt(1 - 0.95**2), (frames,) + shape)
        out = np.empty_like(e)
        out[0] = rng.normal(0.0, scale, shape)
        for t in range(1, frames):
            out[t] = 0.95 * out[t - 1] + e[t]
        return out

    record.mocap_positions[:, :, :2] += ar1(0.5 * MOCAP_NOISE[0], (bodies, 2))
    turn = ar1(0.5 * MOCAP_NOISE[1], (bodies,))  # extra rotation about the plane normal
    w, z = record.mocap_orientations[..., 0].copy(), record.mocap_orientations[..., 3].copy()
    c, s = np.cos(turn / 2), np.sin(turn / 2)
    record.mocap_orientations[..., 0] = c * w - s * z
    record.mocap_orientations[..., 3] = c * z + s * w
    result = identify(record, known_arm(truth))
    fit = result.fit
    assert result.converged
    print("whiteness p", fit.whiteness.p_value, "rho[:5]", np.round(fit.whiteness.rho[:5], 3),
          "lags", fit.whiteness.lags, "inflation", np.round(fit.interval_inflation, 2))
    assert not fit.whiteness.white and fit.whiteness.p_value < 1e-6
    assert fit.whiteness.rho[0] > 10 * fit.whiteness.se[0]
    n = 3
    inflation = fit.interval_inflation[:3 * n]
    assert np.all(inflation >= 1.0)
    assert np.median(inflation) > 1.5
    # The widened intervals are what the report gives, and they hold the truth
    # where the white-noise ones are too narrow.
    sd_white = np.sqrt(np.diag(fit.covariance_white))[:3 * n]
    x_true = np.log(np.concatenate([truth["stiffness"], truth["damping"],
                                    truth["actuator_gain"]]))
    z_white = (fit.x[:3 * n] - x_true) / sd_white
    z = z_white / inflation
    print("z white", np.round(z_white, 2), "z widened", np.round(z, 2))
    assert np.all(np.abs(z) < 3.0)
    from softarm.identify import format_report
    report = format_report(result)
    assert "correlated over time" in report and "Newey-West" in report


def test_white_residuals_are_reported_white():
    truth = draw_arm(302, 2)
    sim = simulate(truth, 5.0, train_seed=2, sim_seed=3)
    result = identify(record_from_simulation(sim), known_arm(truth))
    w = result.fit.whiteness
    print("whiteness p", w.p_value, "inflation", np.round(result.fit.interval_inflation, 3))
    assert w.white and abs(w.rho[0]) < 4 * w.se[0]
    # The sandwich agrees with s² (JᵀJ)⁻¹ up to its own estimation noise.
    assert np.all(result.fit.interval_inflation < 1.25)


# ---------------------------------------------------------------------------
# a fit that does not converge


@pytest.fixture(scope="module")
def short_record(tmp_path_factory):
    d = tmp_path_factory.mktemp("unconverged")
    truth = draw_arm(401, 2)
    log = d / "run.lcmlog"
    write_simulation_log(simulate(truth, 4.0, train_seed=4, sim_seed=5, noise=2.0, dropout=0.05),
                         log)
    return dict(truth=truth, log=log, known=robot_yaml(d / "robot.yaml", truth), dir=d)


def test_a_fit_out_of_budget_exits_4_and_writes_only_with_force(short_record, capsys, repo_root):
    log, known, d = short_record["log"], short_record["known"], short_record["dir"]
    out = d / "identified.yaml"
    # A budget far below what the fit needs: it cannot converge.
    code = cli_main(["identify", str(log), "--config", str(known), "--out", str(out), "--quiet",
                     "--max-simulations", "12"])
    captured = capsys.readouterr()
    assert code == 4
    err = [line for line in captured.err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("softarm identify: error: the fit did not converge")
    assert "Traceback" not in captured.err
    assert "NOT CONVERGED" in captured.out
    assert not out.exists()
    # --force writes it, marked, and still exits 4.
    assert cli_main(["identify", str(log), "--config", str(known), "--out", str(out), "--quiet",
                     "--max-simulations", "12", "--force"]) == 4
    assert "written anyway" in capsys.readouterr().err
    text = out.read_text()
    assert text.startswith("# NOT CONVERGED")
    assert "\n  converged: false" in text
    import yaml
    assert yaml.safe_load(text)["identification"]["converged"] is False
    # The C++ robot loader takes it (it reads `robot` only), directly and as
    # a controller config's robot_file.
    loaded = softarm.load_robot_config(str(out))
    assert loaded["segments"] == 2
    controller = d / "controller.yaml"
    base = (repo_root / "config" / "controller.yaml").read_text()
    import re
    text = re.sub(r"(?m)^robot_file:.*$", f'robot_file: "{out}"', base)
    text = text.replace("body_ids: [-1, 1, 2, 3, 4, 5]", "body_ids: [-1, 1, 2]")
    controller.write_text(text)
    np.testing.assert_allclose(softarm.Controller(str(controller)).actuator_gain,
                               loaded["actuator_gain"])
    # With its budget, the same record converges and is written as converged.
    good = d / "good.yaml"
    assert cli_main(["identify", str(log), "--config", str(known), "--out", str(good),
                     "--quiet"]) == 0
    assert yaml.safe_load(good.read_text())["identification"]["converged"] is True
    assert capsys.readouterr().err == ""


def test_max_simulations_must_be_positive(short_record, capsys):
    assert cli_main(["identify", str(short_record["log"]), "--config", str(short_record["known"]),
                     "--max-simulations", "0"]) == 2
    assert "--max-simulations" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# torn and truncated logs


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("torn")
    truth = draw_arm(501, 2)
    sim = simulate(truth, 3.0, train_seed=1, sim_seed=2)
    log = d / "whole.lcmlog"
    write_simulation_log(sim, log)
    return dict(truth=truth, sim=sim, log=log, known=robot_yaml(d / "robot.yaml", truth), dir=d)


@pytest.mark.parametrize("fraction", [0.90, 0.95, 0.999])
def test_a_torn_log_is_refused_in_one_line(small_log, fraction, capsys):
    data = small_log["log"].read_bytes()
    torn = small_log["dir"] / f"torn_{fraction}.lcmlog"
    torn.write_bytes(data[:int(len(data) * fraction)])
    with pytest.raises(IdentificationError, match="torn log: the last event .* cut off"):
        read_log(torn)
    out = small_log["dir"] / "never.yaml"
    assert cli_main(["identify", str(torn), "--config", str(small_log["known"]), "--out",
                     str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "torn log" in err[0] and "Traceback" not in err[0]
    assert not out.exists()


def test_a_whole_log_and_damage_inside_one(small_log):
    read_log(small_log["log"])  # the untouched log reads
    data = bytearray(small_log["log"].read_bytes())
    data[len(data) // 2:len(data) // 2 + 64] = b"\x00" * 64  # damage in the middle
    damaged = small_log["dir"] / "damaged.lcmlog"
    damaged.write_bytes(bytes(data))
    with pytest.raises(IdentificationError, match="damaged log: no event header at byte"):
        read_log(damaged)
    other = small_log["dir"] / "not_a_log.lcmlog"
    other.write_bytes(b"time,p1a,p1b\n0,50,50\n" * 4)
    with pytest.raises(IdentificationError, match="not an LCM log"):
        read_log(other)


def test_a_log_that_ends_before_its_schedule_is_refused(small_log, capsys):
    """Cut at an event boundary (whole events only): the mocap frames stop at
    1.8 s while the valve commands go on to 3 s; and a closed-loop-style log
    whose PRESSURE tasks (the schedule) reach past its last frame."""
    import lcm

    sim, d = small_log["sim"], small_log["dir"]
    whole = lcm.EventLog(str(small_log["log"]), "r")
    events = [(e.timestamp, e.channel, e.data) for e in whole]
    whole.close()

    def write(path, keep):
        log = lcm.EventLog(str(path), "w", overwrite=True)
        for ts, ch, data in events:
            if keep(ts, ch):
                log.write_event(ts, ch, data)
        log.close()
        return path

    no_late_mocap = write(d / "mocap_stops.lcmlog",
                          lambda ts, ch: not (ch == "SOFTARM_MOCAP" and ts > 1_800_000))
    with pytest.raises(IdentificationError,
                       match=r"truncated log: it ends before the pulse schedule .* valve-command"):
        identify(no_late_mocap, Arm.from_config(str(small_log["known"])))
    assert cli_main(["identify", str(no_late_mocap), "--config", str(small_log["known"]),
                     "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truncated log" in err[0]

    # The schedule as PRESSURE tasks sent ahead, the log cut at 2 s.
    from softarm.task_command_t import task_command_t
    train = pulse_train(2, duration=3.0, seed=1)
    tasks = train.task_commands(start_utime=0)
    path = d / "tasks_ahead.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for msg in tasks:
        log.write_event(0, "SOFTARM_TASK", msg.encode())
    for ts, ch, data in events:
        if ts <= 2_000_000:
            log.write_event(ts, ch, data)
    log.close()
    assert task_command_t.decode(tasks[-1].encode()).utime > 2_100_000
    with pytest.raises(IdentificationError, match=r"truncated log: .* PRESSURE tasks"):
        identify(path, Arm.from_config(str(small_log["known"])))
    assert len(read_log(path).pressure_task_utime) == len(tasks)

    # A sim run's tasks ride in its clocks (SPEC 4): the same schedule inside
    # SOFTARM_SIM_CLOCK messages (a re-sent clock carries them again, counted once).
    from softarm.sim_clock_t import sim_clock_t
    path = d / "tasks_in_clocks.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k, msg in enumerate(tasks):
        clock = sim_clock_t()
        clock.seq, clock.utime = k, msg.utime
        clock.tasks, clock.num_tasks = [msg], 1
        for _ in range(2 if k == 0 else 1):
            log.write_event(0, "SOFTARM_SIM_CLOCK", clock.encode())
    for ts, ch, data in events:
        if ts <= 2_000_000:
            log.write_event(ts, ch, data)
    log.close()
    assert len(read_log(path).pressure_task_utime) == len(tasks)
    with pytest.raises(IdentificationError, match=r"truncated log: .* PRESSURE tasks"):
        identify(path, Arm.from_config(str(small_log["known"])))
