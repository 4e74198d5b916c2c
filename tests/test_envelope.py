"""``loopdyn envelope``: the worst case over a motion envelope and the dynamic capability.

- The efforts at a pose are affine in the acceleration and quadratic in the velocity:
  the parts read off the batched inverse dynamics reproduce it at random states.
- The vertex argument: no random velocity and acceleration in the boxes (nor any vertex
  pair) gives a larger |effort| than reported, and the reported worst case, applied
  through the inverse dynamics, gives it back to 1e-9 with the acceleration at a vertex.
- The velocity part's extremes (:func:`box_quadratic`) against dense sampling and local
  optimisation, for indefinite and singular quadratics.
- The capability polytope: its extreme accelerations, applied through the inverse
  dynamics, put the binding actuator on its rating to 1e-9 and none past it; the closed
  forms agree with scipy's HiGHS linear programmes.
- One process, two processes and an in-process Dask cluster give identical tables.
- The command line: the files, a report that renders in headless Chromium with no
  network resource, bad envelope files refused in one line with nothing written, an
  envelope leaving the workspace reported as violations.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from loopdyn.cli import main
from loopdyn.dynamics.batched import inverse_batch
from loopdyn.envelope import bounds, read_spec, run_envelope
from loopdyn.envelope.report import FILES, capability_csv, margins_csv, requirements_csv
from loopdyn.envelope.spec import parse_spec
from loopdyn.envelope.sweep import load_robot, make_tasks, pose_offsets, run_task

ROBOT = "flight-simulator"
SPEC = """
title = "test envelope"
[surge]
excursion = 0.1
velocity = 0.5
acceleration = 6.0
[sway]
excursion = 0.1
velocity = 0.4
acceleration = 5.0
[heave]
excursion = [-0.1, 0.05]
velocity = 0.5
acceleration = 6.0
[roll]
excursion_deg = 8
velocity_deg = 30
acceleration_deg = 300
[pitch]
excursion_deg = 8
velocity_deg = 30
acceleration_deg = 300
[yaw]
excursion_deg = 10
velocity_deg = 40
acceleration_deg = 400
[sampling]
points = [2, 2, 2, 2, 2, 3]
chunk = 16
"""


@pytest.fixture(scope="module")
def spec():
    return parse_spec(SPEC, "test.toml")


@pytest.fixture(scope="module")
def robot():
    return load_robot(ROBOT)


@pytest.fixture(scope="module")
def limits(robot):
    return np.array([leg.effort_limit[leg.k] for leg in robot.legs])


@pytest.fixture(scope="module")
def chunk(spec, limits):
    """The first task of the sweep, evaluated: per pose the parts and the worst cases."""
    offsets = pose_offsets(spec)
    task = make_tasks(ROBOT, spec, offsets, limits)[0]
    return task, run_task(task)


def _efforts(robot, offset, vel, acc):
    """φ (m, 6) and q̇ at one pose (offset from home) for m states, DOFS order."""
    vel, acc = np.atleast_2d(vel), np.atleast_2d(acc)
    m = len(vel)
    xyz = np.tile(robot.home.p + offset[:3], (m, 1))
    rpy = np.tile(robot.home.rpy + offset[3:], (m, 1))
    out = inverse_batch(robot, np.arange(m, dtype=float), xyz, rpy, vel[:, 3:], vel[:, :3],
                        acc[:, 3:], acc[:, :3], condition=False)
    return out[0], out[2]


def _box(rng, half, m, vertices=0):
    """m points of the box of half-ranges ``half``, the first ``vertices`` at vertices."""
    u = rng.uniform(-1, 1, (m, 6))
    u[:vertices] = np.sign(u[:vertices])
    return u * half


def test_efforts_are_affine_in_acceleration_and_quadratic_in_velocity(robot, spec, chunk,
                                                                      rng) -> None:
    task, res = chunk
    i = 3
    A = res["A"][i]
    vel = _box(rng, spec.velocity, 200)
    acc = _box(rng, spec.acceleration, 200)
    phi, _ = _efforts(robot, task.offsets[i], vel, acc)
    phi_v, _ = _efforts(robot, task.offsets[i], vel, np.zeros((200, 6)))
    # the acceleration enters through A alone, whatever the velocity
    assert np.abs(phi - phi_v - acc @ A.T).max() < 1e-9 * np.abs(phi).max()
    # and the velocity part is the quadratic of the split at that pose
    vel_step = np.where(spec.velocity > 0, spec.velocity, 1.0)
    V, Acc = bounds.design(vel_step, np.where(spec.acceleration > 0, spec.acceleration, 1.0))
    ph, qd = _efforts(robot, task.offsets[i], V, Acc)
    parts = bounds.split(ph[None], qd[None], vel_step, np.where(spec.acceleration > 0,
                                                                 spec.acceleration, 1.0))
    u = vel / vel_step
    model = np.array([bounds.quadratic(parts["Q"][0, j], parts["l"][0, j], parts["g"][0, j], u)
                      for j in range(6)]).T
    assert np.abs(model - phi_v).max() < 1e-9 * np.abs(phi_v).max()


def test_no_sample_of_the_boxes_exceeds_the_reported_maximum(robot, spec, chunk, rng) -> None:
    """At each pose of the chunk: 4096 vertex pairs and 3000 random states."""
    task, res = chunk
    half_v, half_a = spec.velocity, spec.acceleration
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    for i in np.flatnonzero(res["status"] == 0)[:3]:
        vel = np.concatenate([np.repeat(signs * half_v, 64, axis=0), _box(rng, half_v, 3000)])
        acc = np.concatenate([np.tile(signs * half_a, (64, 1)), _box(rng, half_a, 3000, 300)])
        phi, qd = _efforts(robot, task.offsets[i], vel, acc)
        top = res["effort"][i]
        assert np.all(np.abs(phi).max(axis=0) <= top * (1 + 1e-9)), (i, np.abs(phi).max(0), top)
        assert np.all(np.abs(qd).max(axis=0) <= res["rate"][i] * (1 + 1e-9))
        # the rate's maximum is at a vertex of the velocity box: among the 4096 pairs
        assert np.allclose(np.abs(qd[:4096]).max(axis=0), res["rate"][i], rtol=1e-9)


def test_the_maximum_is_attained_at_the_reported_vertex(robot, spec, chunk) -> None:
    task, res = chunk
    for i in np.flatnonzero(res["status"] == 0):
        vel, acc = res["effort_velocity"][i], res["effort_acceleration"][i]
        # the acceleration is a vertex of its box
        assert np.allclose(np.abs(acc), spec.acceleration, rtol=0, atol=1e-15)
        phi, qd = _efforts(robot, task.offsets[i], vel, acc)
        for j in range(6):
            assert abs(phi[j, j] - res["effort_sign"][i, j] * res["effort"][i, j]) < (
                1e-9 * res["effort"][i, j])
        phi, qd = _efforts(robot, task.offsets[i], res["rate_velocity"][i], np.zeros((6, 6)))
        assert np.allclose(np.abs(np.diag(qd)), res["rate"][i], rtol=1e-12)


def _random_quadratics(rng, n, d=6):
    B = rng.normal(size=(n, d, d))
    return (B + B.transpose(0, 2, 1)) / 2, rng.normal(size=(n, d)), rng.normal(size=n)


def test_box_quadratic_against_sampling_and_local_optimisation(rng) -> None:
    from scipy.optimize import minimize

    Q, l, g = _random_quadratics(rng, 24)
    Q[:6, 2, :] = Q[:6, :, 2] = 0.0  # singular: u_2 enters linearly only
    Q[6:12] = -np.abs(Q[6:12]) - 3 * np.eye(6)  # strongly negative diagonal: interior max
    hi, u_hi, lo, u_lo = bounds.box_quadratic(Q, l, g)
    assert np.allclose(bounds.quadratic(Q, l, g, u_hi), hi, rtol=0, atol=1e-12)
    assert np.allclose(bounds.quadratic(Q, l, g, u_lo), lo, rtol=0, atol=1e-12)
    assert np.all(np.abs(u_hi) <= 1) and np.all(np.abs(u_lo) <= 1)
    interior = 0
    for n in range(len(g)):
        u = rng.uniform(-1, 1, (20000, 6))
        u[:4000] = np.sign(u[:4000])
        f = bounds.quadratic(Q[n], l[n], g[n], u)
        best = f.max()
        for _ in range(4):  # local optimisation from random starts
            r = minimize(lambda x, n=n: -bounds.quadratic(Q[n], l[n], g[n], x),
                         rng.uniform(-1, 1, 6), bounds=[(-1, 1)] * 6, method="L-BFGS-B")
            best = max(best, -r.fun)
        assert best <= hi[n] + 1e-9 * max(1, abs(hi[n])), n
        assert f.min() >= lo[n] - 1e-9 * max(1, abs(lo[n])), n
        interior += int(np.any(np.abs(u_hi[n]) < 1 - 1e-9))
    assert interior >= 5  # the maxima in the interior of a face were found


def test_capability_extremes_put_the_binding_actuator_on_its_rating(robot, spec, chunk,
                                                                    limits, rng) -> None:
    task, res = chunk
    scale = np.where(spec.acceleration > 0, spec.acceleration, 1.0)
    for i in np.flatnonzero(res["status"] == 0)[:4]:
        A, g = res["A"][i], res["g"][i]
        for k in range(6):
            for key in ("rest_axis_max", "rest_axis_min"):
                s = res[key][i, k]
                acc = np.zeros(6)
                acc[k] = s
                phi, _ = _efforts(robot, task.offsets[i], np.zeros(6), acc)
                ratio = np.abs(phi[0]) / limits
                assert abs(ratio.max() - 1) < 1e-9, (i, k, key, ratio)
                sense = 1.0 if key.endswith("max") else -1.0
                lp = bounds.axis_extreme_lp(A, g, g, limits, k, sense)
                assert abs(lp - s) < 1e-9 * abs(s)
            # over the velocity envelope: binding at that actuator's worst velocity
            for key, sense in (("cap_axis_max", 1.0), ("cap_axis_min", -1.0)):
                s = res[key][i, k]
                acc = np.zeros(6)
                acc[k] = s
                cs = np.concatenate([A[:, k], -A[:, k]]) * s  # the planes c_j·ṫ <= d_j
                d = np.concatenate([limits - res["b_max"][i], limits + res["b_min"][i]])
                j = int(np.argmin(d - cs))  # the binding one
                act, side = j % 6, (1.0 if j < 6 else -1.0)
                vel = res["b_max_velocity" if side > 0 else "b_min_velocity"][i, act]
                vels = np.vstack([vel, _box(rng, spec.velocity, 300, 64)])
                phi, _ = _efforts(robot, task.offsets[i], vels, np.tile(acc, (len(vels), 1)))
                assert abs(side * phi[0, act] / limits[act] - 1) < 1e-9
                assert np.all(np.abs(phi) <= limits * (1 + 1e-9))
                lp = bounds.axis_extreme_lp(A, res["b_max"][i], res["b_min"][i], limits, k,
                                            sense)
                assert abs(lp - s) < 1e-9 * abs(s)
        # the ball: along the nearest plane's normal, that actuator reaches its rating
        for prefix, b_hi, b_lo in (("rest", g, g), ("cap", res["b_max"][i], res["b_min"][i])):
            r = res[f"{prefix}_ball"][i]
            act, side = int(res[f"{prefix}_ball_actuator"][i]), res[f"{prefix}_ball_side"][i]
            a = A[act] * scale
            acc = side * r * a / np.linalg.norm(a) * scale
            vel = np.zeros(6) if prefix == "rest" else res[
                "b_max_velocity" if side > 0 else "b_min_velocity"][i, act]
            phi, _ = _efforts(robot, task.offsets[i], vel, acc)
            assert abs(side * phi[0, act] / limits[act] - 1) < 1e-9
            assert np.all(np.abs(phi[0]) <= limits * (1 + 1e-9))
            # every direction of that radius is inside: random ones
            dirs = rng.normal(size=(200, 6))
            accs = r * dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * scale
            phi, _ = _efforts(robot, task.offsets[i], np.tile(vel, (200, 1)), accs)
            assert np.all(np.abs(phi) <= limits * (1 + 1e-9))
            assert abs(bounds.ball_lp(A, b_hi, b_lo, limits, scale) - r) < 1e-9 * r


def test_capability_box_agrees_with_the_requirements(chunk, limits) -> None:
    """The whole acceleration box is available at every velocity (box scale ≥ 1)
    exactly where no actuator's worst case exceeds its rating."""
    _, res = chunk
    ok = res["status"] == 0
    fits = np.all(res["effort"][ok] <= limits, axis=1)
    assert np.array_equal(res["cap_box"][ok] >= 1, fits)


@pytest.fixture(scope="module")
def one_core(spec):
    return run_envelope(ROBOT, spec, jobs=1)


def _same(a, b) -> None:
    assert np.array_equal(a.status, b.status)
    assert a.messages == b.messages
    for key in a.fields:
        assert np.array_equal(a.fields[key], b.fields[key], equal_nan=True), key
    for text in (requirements_csv, margins_csv, capability_csv):
        assert text(a) == text(b)


def test_two_processes_give_the_same_tables(spec, one_core) -> None:
    two = run_envelope(ROBOT, spec, jobs=2)
    assert two.workers == "2 processes" and two.pids == 2
    _same(one_core, two)


def test_a_dask_cluster_gives_the_same_tables(spec, one_core) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2,
                            dashboard_address=None) as client:
        on_dask = run_envelope(ROBOT, spec, client=client)
    assert on_dask.workers.startswith("dask")
    _same(one_core, on_dask)


def test_payload_adds_to_the_platform(spec, one_core) -> None:
    text = SPEC.replace("[sampling]", "[payload]\nmass = 300.0\ncom = [0.0, 0.0, 1.0]\n"
                        "inertia = [60.0, 60.0, 40.0]\n[sampling]")
    heavy = parse_spec(text, "payload.toml")
    small = replace(heavy, points=(1,) * 6)
    res = run_envelope(ROBOT, small, jobs=1)
    assert res.mass == pytest.approx(one_core.mass + 300.0)
    light = run_envelope(ROBOT, replace(spec, points=(1,) * 6), jobs=1)
    # at the same pose, every leg carries more of the weight
    assert np.all(res.fields["g"] > light.fields["g"] + 100.0)


def test_the_shipped_example_reads() -> None:
    spec = read_spec("flight-simulator-envelope")
    assert spec.method == "grid" and spec.points == (5,) * 6
    assert spec.acceleration[5] == pytest.approx(np.radians(400))
    path = Path(__file__).resolve().parent.parent / "src" / "loopdyn" / "robots" / (
        "flight-simulator-envelope.toml")
    assert read_spec(path).velocity.tolist() == spec.velocity.tolist()


# --- the command line -------------------------------------------------------------------

@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("envelope")
    spec = folder / "spec.toml"
    spec.write_text(SPEC.replace("points = [2, 2, 2, 2, 2, 3]", "points = [3, 3, 3, 2, 2, 2]")
                    .replace("excursion = [-0.1, 0.05]", "excursion = [-0.55, 0.05]"))
    out = folder / "out"
    return spec, out


def test_command_writes_every_file(report, capsys) -> None:
    spec, out = report
    assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--jobs", "2"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    # one line per actuator (its worst effort and rate), then the closing line
    assert len(err) == 7 and "worst actuator force" in err[-1] and "speed" in err[-1], err
    for name in FILES:
        assert (out / name).is_file(), name
    import json

    data = json.loads((out / "requirements.json").read_text())
    for line, act in zip(err[:6], data["actuators"]):
        assert line.startswith(f"loopdyn: {act['name']}: effort "), line
        said = float(line.split(": effort ")[1].split()[0])
        assert said == pytest.approx(act["max_effort"], rel=1e-4)
    assert data["poses"]["ok"] + data["poses"]["joint-limit"] + data["poses"]["workspace"] \
        == 3 * 3 * 3 * 8
    # heave down to -0.55 m leaves the workspace: violations, not a crash
    kinds = {line.split(",")[7] for line in (out / "violations.csv").read_text().splitlines()[1:]}
    assert kinds & {"workspace", "joint-limit"}, kinds
    assert len((out / "requirements.csv").read_text().splitlines()) == 7


def test_report_is_self_contained(report) -> None:
    spec, out = report
    if not (out / "report.html").exists():
        assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--quiet"]) == 0
    text = (out / "report.html").read_text()
    assert "http://" not in text and "https://" not in text
    assert text.count('src="data:image/png;base64,') == 5
    assert "<link" not in text and "<script" not in text


@pytest.mark.slow
def test_report_renders_in_chromium(report, tmp_path) -> None:
    from loopdyn.errors import PreviewError
    from loopdyn.viz.browser import dark_fraction, find_chromium, screenshot

    try:
        find_chromium()
    except PreviewError as err:
        pytest.skip(f"browser test: {err}")
    spec, out = report
    if not (out / "report.html").exists():
        assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--quiet"]) == 0
    run = screenshot(out / "report.html", tmp_path / "report.png", width=1000, height=1400)
    assert run.console_errors == ()
    assert dark_fraction(run.png) > 0.002  # text and tables drawn
    from PIL import Image

    pixels = np.asarray(Image.open(run.png).convert("RGB"), dtype=float)
    red, green = pixels[..., 0], pixels[..., 1]
    assert (green - red > 40).mean() > 0.001 or (red - green > 40).mean() > 0.001  # maps


BAD = [
    ("[surge]\nexcurion = 0.1\n", "unknown key (did you mean 'excursion'?)"),
    ("[surge]\nexcursion = 0.1\nvelocity = -0.5\n", "must not be negative"),
    ("[surge]\nexcursion = [0.1, -0.1]\n", "lowest above highest"),
    ("[surg]\nexcursion = 0.1\n", "did you mean 'surge'?"),
    ("[roll]\nexcursion = 0.1\nexcursion_deg = 5\n", "not both"),
    ("[surge]\nexcursion = 0.1\n[sampling]\nmethod = \"sobel\"\n", "did you mean 'sobol'?"),
    ("[surge]\nexcursion = 0.1\n[sampling]\npoints = 0\n", "whole numbers"),
    ("[surge]\nexcursion = 0.1\n[payload]\nmass = -3\n", "must not be negative"),
    ("title = 3\n", "expected a string"),
    ("[sampling]\npoints = 3\n", "no degree of freedom"),
    ("[surge\n", "malformed TOML"),
    # every pose out of reach: nothing to report
    ("[heave]\nexcursion = [1.0, 1.2]\n[sampling]\npoints = 2\n", "no pose of the envelope"),
]


@pytest.mark.parametrize("text,message", BAD)
def test_bad_envelope_is_refused_in_one_line(tmp_path, capsys, text, message) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "bad.toml" in err[0], err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_dask_missing_scheduler_is_one_line(tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    spec = tmp_path / "s.toml"
    spec.write_text("[surge]\nexcursion = 0.05\n[sampling]\npoints = 2\n")
    out = tmp_path / "out"
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--dask",
                     "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Dask scheduler" in err[0], err
    assert not out.exists()


def test_rating_option_replaces_the_ratings(tmp_path, capsys) -> None:
    """``--rating f2=5000:0.3``: leg 2 sized against 5 kN and 0.3 m/s (its margins
    1 - requirement / rating), the other legs against their own ratings; a bad NAME is
    one line, exit 2, no folder made."""
    import json

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plain, rated = tmp_path / "plain", tmp_path / "rated"
    assert main(["envelope", ROBOT, str(spec), "-o", str(plain), "--quiet", "--jobs", "1"]) == 0
    assert main(["envelope", ROBOT, str(spec), "-o", str(rated), "--quiet", "--jobs", "1",
                 "--rating", "f2=5000:0.3"]) == 0
    a = json.loads((plain / "requirements.json").read_text())["actuators"]
    b = json.loads((rated / "requirements.json").read_text())["actuators"]
    assert b[1]["effort_rating"] == 5000.0 and b[1]["rate_rating"] == 0.3
    assert b[1]["max_effort"] == a[1]["max_effort"]
    assert b[1]["effort_margin"] == pytest.approx(1 - b[1]["max_effort"] / 5000.0, rel=1e-12)
    assert b[1]["rate_margin"] == pytest.approx(1 - b[1]["max_rate"] / 0.3, rel=1e-12)
    assert [x["effort_rating"] for i, x in enumerate(b) if i != 1] == \
        [x["effort_rating"] for i, x in enumerate(a) if i != 1]
    out = tmp_path / "bad"
    assert main(["envelope", ROBOT, str(spec), "-o", str(out), "--rating", "f7=1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not an actuator" in err
    assert not out.exists()
