"""The aircraft drawing, the x-y path plot, the animations and `pvtol animate`."""

from __future__ import annotations

import contextlib
import io
import math
from dataclasses import replace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import pvtol
from pvtol import PvtolInputError
from pvtol.cli.main import main
from pvtol.model import Params, vector_field
from pvtol.viz.aircraft import MAX_SWEEP, AircraftDrawing
from pvtol.viz.animate import Animation, animate, frame_times
from pvtol.viz.path import plot_path


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def example():
    """The paper's example at eps = 0 and 0.3 (a batch of two), on a fine and on a coarse grid."""
    fine = pvtol.simulate(pvtol.PAPER_X0, 8.0, eps=[0.0, 0.3], t_eval=np.arange(0, 8.0001, 0.01))
    coarse = pvtol.simulate(pvtol.PAPER_X0, 8.0, eps=[0.0, 0.3], t_eval=np.arange(0, 8.0001, 0.4))
    return fine, coarse


def _ended_early(res, k_end: int):
    """res (single) as if it had converged at sample k_end: NaN after it, as the simulator writes."""
    states, inputs = res.states_all.copy(), res.inputs_all.copy()
    states[:, k_end + 1 :] = np.nan
    inputs[:, k_end + 1 :] = np.nan
    return replace(
        res,
        states_all=states,
        inputs_all=inputs,
        status_codes=np.array([int(pvtol.Status.CONVERGED)]),
        end_times=np.array([res.t[k_end]]),
    )


def _axes():
    fig, ax = plt.subplots()
    ax.set_xlim(-5, 5)
    ax.set_ylim(-5, 5)
    return ax


# ---------------------------------------------------------------- the drawing


@pytest.mark.parametrize("theta", [0.0, 0.4, -1.2, math.pi / 2 - 1e-3, 2.5])
def test_the_wing_rotates_with_theta_counter_clockwise(theta):
    d = AircraftDrawing(_axes(), size=0.7)
    d.update(1.0, -2.0, theta)
    xs, ys = d.wing.get_data()
    ends = np.column_stack([xs, ys])
    expected = np.array([[1.0, -2.0]]) + 0.7 * np.array([[-1.0], [1.0]]) * [math.cos(theta), math.sin(theta)]
    np.testing.assert_allclose(ends, expected, atol=1e-12)
    if 0 < theta < math.pi:  # counter-clockwise: the right tip (+x side at theta = 0) goes up
        assert ends[1, 1] > ends[0, 1]
    # the fans sit at the tips, the fuselage at (x, y)
    for fan, end in zip(d.fans, ends):
        centre = fan.get_xy()[:4].mean(axis=0)
        assert np.linalg.norm(centre - end) < 0.1 * 0.7
    np.testing.assert_allclose(d.fuselage.get_xy().mean(axis=0), [1.0, -2.0], atol=0.02)


@pytest.mark.parametrize("theta, u1", [(0.0, 1.0), (0.5, 2.0), (-0.8, 1.5), (0.5, -3.0), (1.3, -0.5)])
def test_the_thrust_arrow_is_the_force_of_eq_1(theta, u1):
    """The arrow is thrust_scale * (the acceleration u1 gives in eq. (1), gravity and eps off):
    its direction follows theta and the sign of u1, its length |u1|."""
    d = AircraftDrawing(_axes(), size=1.0, thrust_scale=0.5)
    d.update(0.5, 0.25, theta, u1=u1, u2=0.0)
    force = vector_field([0, 0, theta, 0, 0, 0], [u1, 0.0], Params(eps=0.0, gravity=1.0))[3:5] + [0.0, 1.0]
    np.testing.assert_allclose(d.thrust_vector, 0.5 * force, atol=1e-12)
    xs, ys = d.thrust.get_data()
    assert (xs[0], ys[0]) == (0.5, 0.25)  # from the centre ...
    tip = d.thrust_head.get_xy()[0]  # ... to the arrowhead's point at centre + vector
    np.testing.assert_allclose(tip, np.array([0.5, 0.25]) + 0.5 * force, atol=1e-12)
    assert d.thrust.get_visible() and d.thrust_head.get_visible()
    if u1 < 0:  # negative thrust points through the belly: against the body's normal
        normal = np.array([-math.sin(theta), math.cos(theta)])
        assert np.dot(d.thrust_vector, normal) < 0
    d.update(0.5, 0.25, theta, u1=2 * u1)
    assert np.linalg.norm(d.thrust_vector) == pytest.approx(2 * 0.5 * abs(u1))


def _signed_sweep(line, centre):
    xs, ys = line.get_data()
    angles = np.unwrap(np.arctan2(np.asarray(ys) - centre[1], np.asarray(xs) - centre[0]))
    return angles[-1] - angles[0]


@pytest.mark.parametrize("u2", [0.5, -0.5, 2.0, -3.0, 100.0, -100.0])
def test_the_moment_arc_turns_with_the_sign_of_u2(u2):
    d = AircraftDrawing(_axes(), size=1.0, moment_scale=0.8)
    d.update(-1.0, 2.0, 0.3, u1=1.0, u2=u2)
    sweep = _signed_sweep(d.moment, (-1.0, 2.0))
    assert np.sign(sweep) == np.sign(u2)  # counter-clockwise for u2 > 0 (theta_ddot = u2)
    assert sweep == pytest.approx(math.copysign(min(0.8 * abs(u2), MAX_SWEEP), u2), rel=1e-9)
    assert d.moment_sweep == pytest.approx(sweep)
    # the arrowhead sits at the end of the arc the sweep arrives at
    xs, ys = d.moment.get_data()
    assert np.linalg.norm(d.moment_head.get_xy()[:3].mean(axis=0) - [xs[-1], ys[-1]]) < 0.3


def test_update_moves_the_same_artists_and_nan_hides_them():
    ax = _axes()
    d = AircraftDrawing(ax, size=0.5, color="C3", label="run")
    first = d.update(0, 0, 0.1, 1.0, 1.0)
    n_artists = len(ax.lines) + len(ax.patches)
    for k in range(20):
        again = d.update(0.1 * k, 0, 0.05 * k, 1.0 + k, -1.0)
        assert [id(a) for a in again] == [id(a) for a in first]
    assert len(ax.lines) + len(ax.patches) == n_artists  # nothing created per frame
    assert d.wing.get_label() == "run"
    d.update(0, 0, 0.1, u1=None, u2=None)  # inputs not given: body only
    assert d.wing.get_visible() and not d.thrust.get_visible() and not d.moment.get_visible()
    d.update(np.nan, 0, 0)
    assert not any(a.get_visible() for a in d.artists) and d.state is None
    with pytest.raises(PvtolInputError, match="size"):
        AircraftDrawing(ax, size=0)
    with pytest.raises(PvtolInputError, match="Axes"):
        AircraftDrawing("not an axes")


# ---------------------------------------------------------------- the path plot


def test_plot_path_draws_the_result_x_y(example):
    fine, _ = example
    fig = plot_path(fine)
    assert plt.fignum_exists(fig.number)  # pyplot-managed
    ax = fig.axes[0]
    paths = [line for line in ax.lines if line.get_label() in ("ε = 0", "ε = 0.3")]
    assert len(paths) == 2
    for i, line in enumerate(paths):
        np.testing.assert_array_equal(line.get_xdata(), fine.states[i, :, 0])
        np.testing.assert_array_equal(line.get_ydata(), fine.states[i, :, 1])
    assert ax.get_aspect() == 1.0
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x$ [L]", "$y$ [L]")  # the notation table, normalized units
    assert "paper" in ax.get_title()
    # start (circle) at x0 for both runs
    starts = [line for line in ax.lines if line.get_marker() == "o"]
    for line in starts:
        np.testing.assert_allclose([line.get_xdata()[0], line.get_ydata()[0]], pvtol.PAPER_X0[:2])


def test_plot_path_on_a_given_axes_with_aircraft_every(example):
    fine, _ = example
    fig, (left, right) = plt.subplots(1, 2)
    got = plot_path(fine.trajectory(1), ax=right, every=2.0, inputs=False, labels=["mine"])
    assert got is fig and not left.lines
    paths = [line for line in right.lines if line.get_label() == "mine"]
    np.testing.assert_array_equal(paths[0].get_xdata(), fine.states[1, :, 0])
    wings = [line for line in right.lines if line.get_linewidth() == 2.5]
    assert len(wings) == 5  # t = 0, 2, 4, 6, 8
    centres = [np.mean(np.column_stack(w.get_data()), axis=0) for w in wings]
    for t, c in zip((0, 2, 4, 6, 8), centres):
        np.testing.assert_allclose(c, fine.states[1, round(t / 0.01), :2], atol=1e-9)
    with pytest.raises(PvtolInputError, match="every"):
        plot_path(fine, every=-1)
    with pytest.raises(PvtolInputError, match="labels"):
        plot_path(fine, labels=["only one"])


# ---------------------------------------------------------------- animations


def test_frames_are_at_a_fixed_rate_and_bounded():
    times, speed = frame_times(0.0, 20.0, 25.0, 1.0, 600)
    assert len(times) == 501 and speed == 1.0
    np.testing.assert_allclose(times, np.arange(501) / 25, atol=1e-12)
    times, speed = frame_times(0.0, 20.0, 25.0, 2.0, 600)
    assert len(times) == 251 and times[-1] == pytest.approx(20.0)
    times, speed = frame_times(0.0, 20.0, 25.0, 1.0, 100)  # too many: faster, exactly max_frames
    assert len(times) == 100 and times[0] == 0.0 and times[-1] == 20.0
    assert speed == pytest.approx(20.0 * 25 / 99) and np.allclose(np.diff(times), speed / 25)
    times, _ = frame_times(0.0, 1.0, 3.0, 1.0, 600)  # 1 s at 3 fps: 0, 1/3, 2/3, 1
    np.testing.assert_allclose(times, [0, 1 / 3, 2 / 3, 1])


def test_the_drawn_state_is_the_interpolated_state(example):
    fine, coarse = example
    anim = animate(coarse, fps=10, max_frames=1000)  # 8 s at 10 fps: frames every 0.1, samples every 0.4
    assert anim.n_frames == 81
    np.testing.assert_allclose(anim.times, np.arange(81) / 10, atol=1e-12)
    for k in (0, 4, 13, 37, 80):
        anim.draw_frame(k)
        for i, drawing in enumerate(anim.drawings):
            assert drawing.state == pytest.approx(tuple(anim.frame_states[i, k, :3]), abs=1e-12)
    # on a sample: the sample itself; between samples: the fine run's state to cubic accuracy
    np.testing.assert_allclose(anim.frame_states[:, ::4], coarse.states, rtol=1e-12, atol=1e-12)
    truth = fine.states[:, ::10, :3]  # the fine grid at the frame times 0, 0.1, ...
    half = pvtol.simulate(pvtol.PAPER_X0, 8.0, eps=[0.0, 0.3], t_eval=np.arange(0, 8.0001, 0.2))
    cubic = [np.max(np.abs(animate(r, fps=10, max_frames=1000).frame_states[..., :3] - truth)) for r in (coarse, half)]
    assert cubic[0] / cubic[1] > 10  # fourth order in the sample spacing (16 for h^4)
    k = np.arange(81)
    lo, hi = coarse.states[:, k // 4, :3], coarse.states[:, np.minimum(k // 4 + 1, 20), :3]
    linear = np.max(np.abs(lo + (k % 4 / 4)[None, :, None] * (hi - lo) - truth))
    assert cubic[0] < linear / 2 and cubic[1] < 2e-3
    assert "paper law" in anim.title and "t = 8.00" in anim.title


def test_overlay_and_side_by_side(example):
    _, coarse = example
    over = animate(coarse, max_frames=5)
    assert len([a for a in over.figure.axes if a.get_visible()]) == 1
    assert {d.ax for d in over.drawings} == {over.axes[0]}
    side = animate(coarse, layout="side-by-side", max_frames=5)
    assert len(side.axes) == 2 and side.drawings[0].ax is not side.drawings[1].ax
    assert side.axes[0].get_xlim() == side.axes[1].get_xlim() and side.axes[0].get_ylim() == side.axes[1].get_ylim()
    assert [a.get_title() for a in side.axes] == ["ε = 0", "ε = 0.3"]
    controllers = {
        name: pvtol.simulate(pvtol.PAPER_X0, 2.0, controller=name, t_eval=[0, 1, 2]) for name in ("paper", "paper-eps")
    }
    both = controllers["paper"].animate(max_frames=3)  # SimulationResult.animate is animate(result)
    assert isinstance(both, Animation) and both.n_frames == 3 and both.runs[0].label == "paper law, ε = 0"
    named = animate(controllers, layout="side-by-side", max_frames=3)
    assert [r.label for r in named.runs] == ["paper", "paper-eps"]


def test_the_trail_fades_and_covers_its_time(example):
    _, coarse = example
    anim = animate(coarse.trajectory(0), fps=10, trail=1.0, max_frames=1000)
    anim.draw_frame(30)  # t = 3: the trail covers t in [2, 3], 10 segments
    segments = anim.trails[0].get_segments()
    assert len(segments) == 10
    np.testing.assert_allclose(segments[0][0], anim.frame_states[0, 20, :2])
    np.testing.assert_allclose(segments[-1][1], anim.frame_states[0, 30, :2])
    alpha = anim.trails[0].get_colors()[:, 3]
    assert np.all(np.diff(alpha) > 0) and alpha[-1] > 0.9 and alpha[0] < 0.3
    whole = animate(coarse.trajectory(0), fps=10, trail=math.inf, max_frames=1000)
    whole.draw_frame(30)
    assert len(whole.trails[0].get_segments()) == 30 and np.all(whole.trails[0].get_colors()[:, 3] == 1.0)
    none = animate(coarse.trajectory(0), fps=10, trail=0, max_frames=1000)
    none.draw_frame(30)
    assert len(none.trails[0].get_segments()) == 0


def test_a_run_that_ended_is_held_faded_with_its_status(example):
    _, coarse = example
    early = _ended_early(coarse.trajectory(1), 10)  # NaN after t = 4
    anim = animate([coarse.trajectory(0), early], fps=5, trail=100.0, max_frames=1000)
    k_after = int(np.searchsorted(anim.times, 6.0))
    anim.draw_frame(k_after)
    held = anim.drawings[1]
    assert held.state == pytest.approx(tuple(coarse.states[1, 10, :3]))
    assert not held.thrust.get_visible() and held.wing.get_alpha() < 1
    assert anim.notes[1].get_visible() and anim.notes[1].get_text() == "converged"
    assert not anim.notes[0].get_visible() and anim.drawings[0].wing.get_alpha() is None
    # the trail stops where the run stopped
    np.testing.assert_allclose(anim.trails[1].get_segments()[-1][1], coarse.states[1, 10, :2])


def test_bad_arguments_are_refused(example):
    _, coarse = example
    for kwargs, needle in [
        ({"layout": "grid"}, "layout"),
        ({"fps": 0}, "fps"),
        ({"speed": -1}, "speed"),
        ({"trail": -1}, "trail"),
        ({"max_frames": 0}, "max_frames"),
        ({"labels": ["a"]}, "labels"),
        ({"xlim": (1, 0)}, "xlim"),
        ({"ax": "x"}, "ax"),
        ({"t_start": 5, "t_stop": 1}, "t_start"),
        ({"fps": math.nan}, "fps"),
        ({"trail": np.array([1.0, 2.0])}, "trail"),
        ({"trail": -math.inf}, "trail"),
        ({"figsize": (4, 0)}, "figsize"),
        ({"figsize": 4}, "figsize"),
    ]:
        with pytest.raises(PvtolInputError, match=needle):
            animate(coarse, **kwargs)
    with pytest.raises(PvtolInputError, match="SimulationResult"):
        animate([coarse, "not a result"])
    for kwargs, needle in [  # extreme but well-formed: refused, not an OverflowError or a NaN frame time
        ({"fps": 1e-308}, r"fps must be in \[0.1, 1000\]"),
        ({"fps": 1e308}, r"fps must be in \[0.1, 1000\]"),
        ({"fps": 0.1, "speed": 1e300}, "speed must be in"),
        ({"speed": 1e-300}, "speed must be in"),
    ]:
        with pytest.raises(PvtolInputError, match=needle):
            animate(coarse, **kwargs)


def test_paths_too_far_out_to_draw_are_refused_not_a_zero_division():
    from pvtol import simulate

    far = simulate([1e150, 0, 0, 0, 0, 0], 0.2, t_eval=[0.0, 0.1, 0.2])  # x stays 1e150: no width at float precision
    with pytest.raises(PvtolInputError, match=r"xlim: the paths span .* cannot be drawn"):
        animate(far)
    anim = animate(far, xlim=(1e150 - 1e140, 1e150 + 1e140), ylim=(-1e140, 1e140), max_frames=2)
    assert anim.n_frames == 2


def test_gif_and_html_are_written_and_readable(example, tmp_path):
    from PIL import Image

    _, coarse = example
    anim = animate(coarse, max_frames=4, trail=2.0)
    path = anim.save(tmp_path / "run.gif", dpi=20)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 4
    html = anim.save(tmp_path / "run.html", dpi=20).read_text(encoding="utf-8")
    assert "<img" in html and html.count("data:image/png;base64") >= 1 and "animation" in html.lower()
    inline = anim._repr_html_()
    assert "<script" in inline and "frames[3]" in inline and "frames[4]" not in inline
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif", "run.html"]  # no temporary file left


def test_mp4_without_ffmpeg_and_unknown_suffixes_are_clear_errors(example, tmp_path, monkeypatch):
    import matplotlib.animation as manim

    _, coarse = example
    anim = animate(coarse, max_frames=2)
    monkeypatch.setattr(manim.writers, "is_available", lambda name: False)
    with pytest.raises(PvtolInputError, match=r"ffmpeg.*\.gif"):
        anim.save(tmp_path / "run.mp4")
    with pytest.raises(PvtolInputError, match=r"\.gif, \.mp4, \.html"):
        anim.save(tmp_path / "run.avi")
    assert not list(tmp_path.iterdir())


def test_an_interrupted_save_leaves_no_file(example, tmp_path, monkeypatch):
    _, coarse = example
    anim = animate(coarse, max_frames=5)
    real = Animation.draw_frame

    def interrupt_at_3(self, k):
        if k == 3:
            raise KeyboardInterrupt
        return real(self, k)

    monkeypatch.setattr(Animation, "draw_frame", interrupt_at_3)
    with pytest.raises(KeyboardInterrupt):
        anim.save(tmp_path / "run.gif", dpi=20)
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- pvtol animate


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["animate", *argv])
    return code, out.getvalue(), err.getvalue()


def test_cli_simulates_and_writes_a_gif(tmp_path):
    from PIL import Image

    out = tmp_path / "anim.gif"
    code, stdout, err = _cli(
        [
            "--x0",
            "2,4,1.0471975511965976,3,1,1",
            "--eps",
            "0,0.3",
            "--t-final",
            "2",
            "--max-frames",
            "3",
            "--dpi",
            "20",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert code == 0, err
    assert "ε = 0: finished" in stdout and "ε = 0.3: finished" in stdout and f"wrote {out}" in stdout
    with Image.open(out) as im:
        assert im.n_frames == 3
    assert [p.name for p in tmp_path.iterdir()] == ["anim.gif"]


def test_cli_animates_a_saved_result(tmp_path, example):
    _, coarse = example
    saved = coarse.save(tmp_path / "run.npz")
    code, stdout, err = _cli(
        [
            "--input",
            str(saved),
            "--layout",
            "side-by-side",
            "--fps",
            "5",
            "--speed",
            "4",
            "--dpi",
            "20",
            "--no-progress",
            "--out",
            str(tmp_path / "run.html"),
        ]
    )
    assert code == 0, err
    assert "11 frames at 5 fps, t = 0 ... 8" in stdout  # 8 s at 4x speed and 5 fps
    assert "frames[10]" in (tmp_path / "run.html").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--out", "{dir}/a.avi"], "--out: cannot tell the file type"),
        (["--out", "{dir}/a.mp4"], "--out: cannot write .mp4: matplotlib finds no ffmpeg"),
        (["--out", "{dir}/missing/a.gif"], "--out: folder"),
        (["--eps", "0,,0.3", "--out", "{dir}/a.gif"], "--eps: expected comma-separated numbers"),
        (["--eps", "0,nan", "--out", "{dir}/a.gif"], "--eps: 'nan' is not finite"),
        (["--controllers", "paper,nope", "--out", "{dir}/a.gif"], "--controllers: unknown controller 'nope'"),
        (["--controllers", "paper,paper", "--out", "{dir}/a.gif"], "--controllers: paper given twice"),
        (["--x0", "0,0,1.6,0,0,0", "--out", "{dir}/a.gif"], "--x0: "),
        (["--input", "{dir}/none.npz", "--out", "{dir}/a.gif"], "--input: no such file"),
        (["--input", "{dir}/none.npz", "--eps", "0", "--out", "{dir}/a.gif"], "--eps: not with --input"),
        (["--layout", "grid", "--out", "{dir}/a.gif"], "--layout: unknown layout 'grid'"),
        (["--max-frames", "0", "--out", "{dir}/a.gif"], "--max-frames: must be >= 1"),
        (["--fps", "-1", "--out", "{dir}/a.gif"], "--fps"),
        (["--fps", "1e-308", "--out", "{dir}/a.gif"], "--fps must be in [0.1, 1000]"),
        (["--fps", "1e308", "--out", "{dir}/a.gif"], "--fps must be in [0.1, 1000]"),
        (["--speed", "1e308", "--out", "{dir}/a.gif"], "--speed must be in [1e-06, 1e+06]"),
        (["--speed", "1e-308", "--out", "{dir}/a.gif"], "--speed must be in [1e-06, 1e+06]"),
        (["--x0", "1e308,0,0,0,0,0", "--out", "{dir}/a.gif"], "--x0: 1e+308 is out of range"),
        (["--x0", "0,1e150,0,0,0,0", "--out", "{dir}/a.gif"], "--x0: 1e+150 is out of range"),
        (["--x0", "0,0,0,1e300,0,0", "--out", "{dir}/a.gif"], "--x0: 1e+300 is out of range"),
        (["--input", "{dir}/../text.npz", "--out", "{dir}/a.gif"], "is not a pvtol results file"),
        (["--eps", ",".join(["0"] * 5), "--controllers", "all", "--out", "{dir}/a.gif"], "--eps: 8 controller(s) x 5"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2_and_no_file(argv, needle, tmp_path, monkeypatch):
    import matplotlib.animation as manim

    tmp_path = tmp_path / "out"
    tmp_path.mkdir()
    (tmp_path.parent / "text.npz").write_text("a text file, not an archive\n")
    monkeypatch.setattr(manim.writers, "is_available", lambda name: False)
    code, stdout, err = _cli([a.replace("{dir}", str(tmp_path)) for a in argv])
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("pvtol animate: error: "), err
    assert needle in err, err
    assert not list(tmp_path.iterdir())


def test_cli_ctrl_c_while_writing_leaves_no_file(tmp_path, monkeypatch):
    real = Animation.draw_frame

    def interrupt_at_2(self, k):
        if k == 2:
            raise KeyboardInterrupt
        return real(self, k)

    monkeypatch.setattr(Animation, "draw_frame", interrupt_at_2)
    code, _, err = _cli(
        ["--t-final", "1", "--max-frames", "4", "--dpi", "20", "--no-progress", "--out", str(tmp_path / "a.gif")]
    )
    assert code == 130 and err.strip() == "pvtol animate: interrupted"
    assert not list(tmp_path.iterdir())
