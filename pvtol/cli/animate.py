"""`pvtol animate`: an animation of the aircraft (GIF, MP4 or HTML), simulated here or read from a result."""

from __future__ import annotations

import argparse

from .. import PvtolInputError
from .._validate import _show, choice
from ._common import (
    add_simulation_options,
    changed_flags,
    check_file,
    finite,
    named,
    nonnegative,
    numbers,
    path,
    positive,
    positive_int,
    simulation_flags,
    simulation_options,
    wrote,
)

#: the option groups whose fields are flags of this command (the plant's eps is --eps, one run each)
GROUPS = ("integration",)
VALUE_OPTIONS = (
    "--out",
    "--input",
    "--x0",
    "--eps",
    "--controllers",
    "--t-final",
    "--dt-out",
    "--layout",
    "--fps",
    "--speed",
    "--trail",
    "--max-frames",
    "--dpi",
    *simulation_flags(GROUPS),
)
#: the options that say what to simulate: not with --input, which animates a saved result as it is
SIMULATION_OPTIONS = ("x0", "eps", "controllers", "t_final", "dt_out")
#: the paper's section-5 initial state (2, 4, pi/3, 3, 1, 1), the default --x0
PAPER_X0 = (2.0, 4.0, 1.0471975511965976, 3.0, 1.0, 1.0)
#: the largest |value| of an --x0 component: an aircraft that starts farther out cannot be drawn at float precision
X0_LIMIT = 1e6


def eps_list(text: str) -> tuple[float, ...]:
    """Comma-separated finite numbers, at least one: "0,0.3"."""
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(p == "" for p in parts):
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers such as 0,0.3, got {_show(text)}")
    return tuple(finite(p) for p in parts)


def controller_list(text: str) -> tuple[str, ...]:
    """Comma-separated controller names, each once, or "all"."""
    from ..controllers import available

    names = [p.strip() for p in text.split(",")]
    if names == ["all"]:
        return tuple(available())
    if any(n == "" for n in names):
        raise argparse.ArgumentTypeError(f"expected comma-separated controller names, got {_show(text)}")
    try:
        for n in names:
            choice("controller", n, available())
    except PvtolInputError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (or all)") from None
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise argparse.ArgumentTypeError(f"{', '.join(twice)} given twice; give each controller once")
    return tuple(names)


def add_parser(sub) -> None:
    from ..viz.animate import ANIMATION_FORMATS, DEFAULT_MAX_FRAMES, FPS_RANGE, LAYOUTS, SPEED_RANGE

    p = sub.add_parser(
        "animate",
        allow_abbrev=False,
        help="animate the aircraft (GIF, MP4, HTML)",
        description="Simulate the closed loop for every controller and plant eps given (or read a "
        "saved result with --input) and write an animation of the aircraft: its body, "
        "thrust vector and rolling moment, a fading trail, the time, eps and controller "
        "in the title. Runs are overlaid on one plot or drawn side by side.",
    )
    p.add_argument(
        "--out",
        type=path,
        required=True,
        metavar="FILE",
        help=f"the animation: {', '.join('FILE' + s for s in ANIMATION_FORMATS)} (.mp4 needs ffmpeg)",
    )
    p.add_argument(
        "--input",
        type=path,
        metavar="RESULT.npz",
        help="animate a result saved by pvtol simulate --out FILE.npz or SimulationResult.save (instead of simulating)",
    )
    p.add_argument(
        "--x0",
        type=numbers(6),
        metavar="X,Y,THETA,XDOT,YDOT,THETADOT",
        help=f"initial state, each |value| <= {X0_LIMIT:g} (default: the paper's 2,4,pi/3,3,1,1)",
    )
    p.add_argument("--eps", type=eps_list, metavar="E,E,...", help="the plant's eps, one run each (default: 0)")
    p.add_argument(
        "--controllers",
        type=controller_list,
        metavar="A,B,...",
        help="controllers, one run each for every eps, or all (default: paper)",
    )
    p.add_argument("--t-final", type=positive, metavar="T", help="horizon (default: 20)")
    p.add_argument(
        "--dt-out",
        type=positive,
        metavar="DT",
        help="spacing of the simulated samples; the frames are interpolated between them (default: 0.04)",
    )
    add_simulation_options(p, GROUPS)  # every field of the groups (pvtol.simulation.options)
    p.add_argument(
        "--layout",
        type=named("layout", lambda: LAYOUTS),
        default="overlay",
        metavar="NAME",
        help=f"{' or '.join(LAYOUTS)} (default: %(default)s)",
    )
    p.add_argument(
        "--fps",
        type=positive,
        default=25.0,
        metavar="F",
        help=f"frames per second, {FPS_RANGE[0]:g} ... {FPS_RANGE[1]:g} (default: 25)",
    )
    p.add_argument(
        "--speed",
        type=positive,
        default=1.0,
        metavar="S",
        help=f"simulation time per second of video, {SPEED_RANGE[0]:g} ... {SPEED_RANGE[1]:g} "
        "(default: 1; raised if the frames would exceed --max-frames)",
    )
    p.add_argument(
        "--trail",
        type=nonnegative,
        default=3.0,
        metavar="T",
        help="length of the fading trail, in simulation time (default: 3; 0: none)",
    )
    p.add_argument(
        "--max-frames",
        type=positive_int,
        default=DEFAULT_MAX_FRAMES,
        metavar="N",
        help="most frames (default: %(default)s)",
    )
    p.add_argument("--dpi", type=positive, default=80.0, metavar="D", help="resolution (default: 80)")
    p.add_argument("--no-inputs", action="store_true", help="do not draw the thrust vector and rolling moment")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _simulate(args):
    import numpy as np

    import pvtol

    from ..controllers import make
    from ..simulation import output_grid
    from ..viz._runs import MAX_RUNS

    x0 = args.x0 if args.x0 is not None else PAPER_X0
    far = [v for v in x0 if abs(v) > X0_LIMIT]
    if far:
        raise PvtolInputError(
            f"--x0: {far[0]:g} is out of range; give each value within +-{X0_LIMIT:g} (the aircraft is drawn to scale)"
        )
    eps = args.eps if args.eps is not None else (0.0,)
    names = args.controllers if args.controllers is not None else ("paper",)
    if len(names) * len(eps) > MAX_RUNS:
        raise PvtolInputError(
            f"--eps: {len(names)} controller(s) x {len(eps)} eps = {len(names) * len(eps)} runs, "
            f"more than the {MAX_RUNS} one animation draws; give fewer"
        )
    t_final = args.t_final if args.t_final is not None else 20.0
    grid = output_grid(t_final, args.dt_out if args.dt_out is not None else min(0.04, t_final))
    controllers = [make(n) for n in names]
    for ctrl in controllers:
        why = ctrl.domain_error(np.array([x0]))
        if why:
            raise PvtolInputError(f"--x0: {why} (controller {ctrl.name!r})")
    options = simulation_options(args, GROUPS)
    return [pvtol.simulate(x0, t_final, eps=list(eps), controller=ctrl, t_eval=grid, **options) for ctrl in controllers]


def _load(text: str):
    from pathlib import Path

    from .._validate import regular_file
    from ..simulation import SimulationResult

    regular_file("--input", Path(text), exists=True)
    try:
        return [SimulationResult.load(text)]
    except PvtolInputError as exc:
        raise PvtolInputError(f"--input: {exc}") from None


def run(args) -> int:
    from ..viz.animate import ANIMATION_FORMATS, animate, check_dpi, check_format, check_fps, check_speed

    out = check_file("--out", args.out, ANIMATION_FORMATS)
    try:
        check_format(out.suffix)
    except PvtolInputError as exc:
        raise PvtolInputError(f"--out: {exc}") from None
    check_dpi(args.dpi)  # before any work, as the output path
    check_fps(args.fps)
    check_speed(args.speed)
    if args.input is not None:
        given = [f"--{k.replace('_', '-')}" for k in SIMULATION_OPTIONS if getattr(args, k) is not None]
        given += changed_flags(args, GROUPS)
        if given:
            raise PvtolInputError(
                f"{given[0]}: not with --input, which animates the saved result as it is; give one or the other"
            )
        results = _load(args.input)
    else:
        results = _simulate(args)
    anim = animate(
        results,
        layout=args.layout,
        fps=args.fps,
        speed=args.speed,
        trail=args.trail,
        max_frames=args.max_frames,
        inputs=not args.no_inputs,
    )
    for r in anim.runs:
        print(
            f"{r.label}: {r.status.replace('_', ' ')}"
            + (f" at t = {r.result.t_end:.4g}" if r.status != "finished" else ""),
            flush=True,
        )
    path = anim.save(out, dpi=args.dpi, progress=not args.no_progress)
    wrote(
        f"{path} ({anim.n_frames} frames at {anim.fps:g} fps, t = {anim.times[0]:g} ... {anim.times[-1]:g}, "
        f"{anim.speed:.3g}x speed)"
    )
    return 0
