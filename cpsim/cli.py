"""The ``cpsim`` command. Errors a user can cause print one line to stderr and exit 2."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cpsim._version import __version__
from cpsim.errors import CpsimError

#: Default folder for run outputs: out/<scenario name>.
OUT_ROOT = Path("out")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _print_summary(metrics: dict[str, Any]) -> None:
    def f(v: Any, fmt: str) -> str:
        return "null" if v is None else format(v, fmt)

    print(f"  tracking rms {f(metrics['tracking_rms_rad'], '.2e')} rad, "
          f"max {f(metrics['tracking_max_rad'], '.2e')} rad; "
          f"goal error {f(metrics['goal_error_rad'], '.2e')} rad; "
          f"time to goal {f(metrics['time_to_goal_s'], '.3f')} s")
    print(f"  peak torque {f(metrics['peak_torque_nm'], '.1f')} N m, "
          f"saturation {f(metrics['saturation_fraction'], '.3f')}, "
          f"phase delay {f(metrics['phase_delay_s'], '.3f')} s"
          + ("" if metrics.get("hand_final_error_m") is None else
             f", hand error {metrics['hand_final_error_m'] * 1e3:.1f} mm"))
    print(f"  deviation from the nominal plan rms {f(metrics['deviation_rms_rad'], '.2e')} "
          f"rad, max {f(metrics['deviation_max_rad'], '.2e')} rad; hand path "
          f"{f(metrics['hand_path_deviation_m'], '.3f')} m; effort "
          f"{f(metrics['effort_nm2s'], '.1f')} N^2 m^2 s")
    if metrics["diverged"]:
        print(f"  DIVERGED at {metrics['diverged_at_s']:.3f} s: {metrics['diverged_cause']}")
    for msg in metrics.get("fit_warnings") or ():
        print(f"cpsim: warning: {msg}", file=sys.stderr)
    if "ball_found" in metrics:
        _print_vision_summary(metrics)


def _print_vision_summary(m: dict[str, Any]) -> None:
    """Found at, estimate error, hand to ball, frames lost, and why."""
    v = m.get("vision", {})
    found = (f"found at {m['ball_acquired_s']:.3f} s" if m["ball_found"] else "never found")
    est = m.get("ball_estimate_error_m")
    by_cause = v.get("frames_missing_by_cause", {})
    why = ", ".join(f"{c} {n}" for c, n in by_cause.items() if c != "occluded by hand")
    hand = by_cause.get("occluded by hand", 0)
    print(f"  vision: ball {found} (searched {m['search_time_s']:.2f} s); estimate error "
          + ("null" if est is None else f"{est * 1e3:.1f} mm")
          + f"; hand to ball {m['hand_to_ball_m'] * 1e3:.1f} mm; "
          f"frames lost {'null' if m['frames_lost'] is None else m['frames_lost']}"
          + (f" ({why})" if why else "")
          + (f"; own hand in front {hand}" if hand else "")
          + f"; status {v.get('final_status')}")


def _overrides(items: Sequence[str]) -> dict[str, Any]:
    from cpsim.scenario import parse_override

    return dict(parse_override(s) for s in items)


def _no_opengl_unless_rendering(args: argparse.Namespace, scenario: Any) -> None:
    """A ``cpsim run`` process that draws no frame loads no OpenGL stack. MuJoCo picks its GL
    backend from MUJOCO_GL once, on import (EGL and PyOpenGL are ~7 MB resident), so this is
    decided before MuJoCo is imported, and only for a process that is this command (``main``
    called with the process's own arguments): a caller that goes on in the same process may
    still render. A scenario with an addon (vision renders its eye cameras) keeps GL."""
    if (getattr(args, "own_process", False) and not args.video and not scenario.extra
            and "mujoco" not in sys.modules):
        before = os.environ.get("MUJOCO_GL")
        os.environ["MUJOCO_GL"] = "disable"
        import mujoco  # noqa: F401 - reads MUJOCO_GL here, once
        # The user's value back: a frame drawn later in this process (cpsim.render.backend
        # picks its context class itself) or in a child would otherwise find GL disabled.
        if before is None:
            del os.environ["MUJOCO_GL"]
        else:
            os.environ["MUJOCO_GL"] = before


def cmd_run(args: argparse.Namespace) -> int:
    from cpsim.outputs import check_out_dir, write_run
    from cpsim.scenario import load_scenario

    overrides = _overrides(args.set)
    if args.seed is not None:
        overrides["run.seed"] = args.seed
    if args.robot is not None:
        overrides["robot.name"] = args.robot
    scenario = load_scenario(args.scenario, overrides)
    _no_opengl_unless_rendering(args, scenario)
    from cpsim.sim import run

    video_opts = _video_options(args) if args.video else None
    # The name cannot leave out/ (load_scenario checks it); a bad --out is refused now, not
    # after the simulation.
    out = Path(args.out) if args.out else OUT_ROOT / scenario.name
    check_out_dir(out)
    result = run(scenario, coupling=False if args.no_coupling else None, progress=True)

    def extra(tmp: Path) -> None:
        if video_opts is not None:
            from cpsim.render.video import render_video

            render_video([result], tmp / video_opts.pop("name"), **video_opts)
            from cpsim.render.filmstrip import write_filmstrip

            write_filmstrip(result, tmp / "filmstrip.png")

    paths = write_run(result, out, extra=extra)
    print(f"{scenario.name}: wrote {', '.join(p.name for p in paths.values())} to {out}/")
    _print_summary(result.metrics)
    if result.metrics.get("failure"):
        sys.stderr.write(f"cpsim: run failed: {result.metrics['failure']}\n")
        return 1
    # A diverged run is a failed run; its outputs are kept for inspection.
    return 1 if result.diverged else 0


def _video_options(args: argparse.Namespace) -> dict[str, Any]:
    opts: dict[str, Any] = {"name": "video.gif" if args.gif else "video.mp4"}
    for key in ("camera", "width", "height", "fps", "speed"):
        if getattr(args, key, None) is not None:
            opts[key] = getattr(args, key)
    from cpsim.render.video import check_video_options

    check_video_options(**{k: v for k, v in opts.items() if k != "name"})
    if getattr(args, "quality", None):
        opts["settings"] = args.quality
    return opts


def cmd_list(args: argparse.Namespace) -> int:
    from cpsim.scenario import load_scenario, scenarios_dir

    files = sorted(scenarios_dir().glob("*.toml"))
    width = max(len(f.stem) for f in files)
    for f in files:
        sc = load_scenario(f, check_names=False)
        print(f"{f.stem:<{width}}  {sc.run['description']}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from cpsim.check import check_expectations, check_golden, load_golden, write_golden
    from cpsim.robots import shipped_robots
    from cpsim.scenario import load_scenario, scenarios_dir
    from cpsim.sim import run

    names = args.scenarios or [f.stem for f in sorted(scenarios_dir().glob("*.toml"))]
    robot = {"robot.name": args.robot} if args.robot else None
    if args.robot and not args.scenarios:
        # On another robot, the scenarios it has goldens for (scenarios/golden/<robot>/).
        from cpsim.check import golden_dir
        from cpsim.robots import load_spec

        names = sorted(p.stem for p in golden_dir(load_spec(args.robot).name).glob("*.json"))
        if not names:
            raise CpsimError(f"--robot {args.robot}: no golden files in "
                             f"{golden_dir(load_spec(args.robot).name)}; allowed: a robot "
                             "with goldens, or name the scenarios (cpsim check NAME --robot "
                             f"{args.robot} --update)")
    scenarios = [load_scenario(n, robot) for n in names]  # validate all before running any
    shipped = shipped_robots()
    failed = 0
    rows = []
    for sc in scenarios:
        result = run(sc)
        # The bounds that hold on this robot ([expect], [expect_robot.NAME]).
        findings = check_expectations(result.metrics, sc.expect)
        skipped = len(sc.expect_skipped)
        golden = load_golden(sc.name, sc.robot["name"])
        if args.update:
            path = write_golden(sc.name, result.metrics, sc.robot["name"])
            note = f"golden written: {path}"
        elif golden is None:
            note = "no golden file (run cpsim check --update)"
            findings.append(_missing_golden())
        else:
            findings += check_golden(result.metrics, golden)
            note = (f"({skipped} bounds not applied on {sc.robot['name']}: "
                    + ", ".join(sc.expect_skipped) + ")") if skipped else ""
        # A table for a robot nobody ships (a typo, or a robot folder of the user's) applies
        # only when the run is on that robot: say so rather than ignore it silently.
        strays = [n for n in sc.expect_robots if n not in shipped and n != sc.robot["name"]]
        if strays:
            tables = ", ".join(f"[expect_robot.{n}]" for n in strays)
            note += f" ({tables}: no shipped robot of that name)"
        bad = [f for f in findings if not f.ok and not (args.update and f.source == "golden")]
        failed += bool(bad)
        rows.append((sc.name, "FAIL" if bad else "ok", result.metrics, bad, note))
        print(f"{sc.name:<16} {'FAIL' if bad else 'ok':<5} "
              f"rms {result.metrics['tracking_rms_rad']:.2e} rad  "
              f"goal {result.metrics['goal_error_rad']:.2e} rad  "
              f"peak {result.metrics['peak_torque_nm']:7.1f} N m  {note}")
        for f in bad:
            print(f"    {f.source}: {f.metric} = {f.value} not {f.reference}")
    print(f"{len(rows) - failed}/{len(rows)} scenarios pass")
    return 1 if failed else 0


def _missing_golden() -> Any:
    from cpsim.check import Finding

    return Finding("golden", None, "a golden file", False, "golden")


def cmd_fit(args: argparse.Namespace) -> int:
    import warnings

    from cpsim.demo_io import read_demo
    from cpsim.errors import FitWarning, InputError
    from cpsim.limits import MAX_BASIS, check_count
    from cpsim.outputs import atomic_file, check_out_file
    from cpsim.policy import fit

    check_count("--n-basis", args.n_basis, MAX_BASIS, "the scenario maximum of policy.n_basis")
    check_out_file(args.out)
    t, y, joints = read_demo(args.demo)  # at most MAX_SAMPLES samples, at most 600 s long
    try:
        with warnings.catch_warnings():  # reported below, with the joint names
            warnings.simplefilter("ignore", FitWarning)
            pol = fit(t, y, n_basis=args.n_basis, method=args.method, kind=args.kind)
    except InputError as e:
        raise InputError(f"{args.demo}: {e}") from None
    try:
        with atomic_file(args.out) as tmp:
            pol.save(tmp)
    except ValueError:  # JSON refuses NaN: the fit did not converge to finite numbers
        raise InputError(f"{args.demo}: the fitted policy is not finite; allowed: a demo "
                         "whose values and steps a fit can follow") from None
    names = joints or [f"dof{i}" for i in range(y.shape[1])]
    print(f"wrote {args.out}: {pol.kind}, {pol.n_dof} DOF x {pol.n_basis} basis ({args.method})")
    for n, e in zip(names, pol.fit_error, strict=True):
        print(f"  {n}: fit error (reproduction, RMS / range) {e * 100:.3f} %")
    for msg in pol.fit_warnings(names):
        print(f"cpsim: warning: {args.demo}: {msg}", file=sys.stderr)
    return 0


def cmd_metrics(args: argparse.Namespace) -> int:
    """Recompute a run's metrics from its saved log alone (the log is the product)."""
    import json

    from cpsim.outputs import write_json
    from cpsim.sim import compute_metrics, load_log

    if args.out:
        from cpsim.outputs import check_out_file

        check_out_file(args.out)
    res = load_log(args.log)
    if "vision" in res.meta:
        raise CpsimError(f"{args.log}: a vision run; allowed: a log without [vision] (the "
                         "vision metrics need the eye cameras, which the log does not keep)")
    metrics = compute_metrics(res.log, res.meta)
    if args.out:
        write_json(args.out, metrics)
        print(f"wrote {args.out}")
    else:
        print(json.dumps(metrics, indent=2, allow_nan=False))
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from cpsim.outputs import check_out_file
    from cpsim.render.video import render_video
    from cpsim.sim import load_log

    opts = _video_options(args)
    opts.pop("name")
    check_out_file(args.out)
    results = [load_log(p) for p in args.logs]
    if len(results) > 1 and not args.side_by_side:
        raise CpsimError("several logs need --side-by-side (or render them one at a time)")
    render_video(results, Path(args.out), **opts)
    print(f"wrote {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cpsim", description="Control policies learned by imitation, on a "
                "simulated 30-DOF humanoid (MuJoCo + Pinocchio).")
    p.add_argument("--version", action="version", version=f"cpsim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    r = sub.add_parser("run", help="run a scenario; write metrics.json, log.npz, run.json, "
                       "plot.png")
    r.add_argument("scenario", help="a scenario file, or the name of a shipped one (cpsim list)")
    r.add_argument("--out", help="output folder (default: out/<scenario name>)")
    r.add_argument("--no-coupling", action="store_true", help="run without the coupling terms")
    r.add_argument("--seed", type=int, help="override run.seed")
    r.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario value, e.g. --set coupling.alpha_pr=100")
    r.add_argument("--video", action="store_true", help="also render video.mp4 and a filmstrip")
    r.add_argument("--robot", metavar="NAME_OR_DIR", help="run on this robot (a shipped "
                   "robot, cpsim robot list, or a robot folder); overrides [robot] name")
    _add_video_args(r)
    r.set_defaults(func=cmd_run)

    ls = sub.add_parser("list", help="list the shipped scenarios")
    ls.set_defaults(func=cmd_list)

    c = sub.add_parser("check", help="run scenarios against their expectations and golden "
                       "metrics; exit 1 on a regression")
    c.add_argument("scenarios", nargs="*", help="scenario files or names (default: all shipped)")
    c.add_argument("--update", action="store_true", help="rewrite the golden metrics files")
    c.add_argument("--robot", metavar="NAME_OR_DIR", help="check on this robot, against its "
                   "goldens (scenarios/golden/<robot>/; default: the scenarios it has goldens "
                   "for)")
    c.set_defaults(func=cmd_check)

    f = sub.add_parser("fit", help="fit a policy to a demonstration (CSV or NPZ)")
    f.add_argument("demo", help="CSV (a header row, then a time column and one column per "
                   "joint) or NPZ (t, y)")
    f.add_argument("--out", required=True, help="policy JSON to write")
    f.add_argument("--n-basis", type=int, default=25)
    f.add_argument("--method", choices=("rls", "lwr", "lsq"), default="rls")
    f.add_argument("--kind", choices=("cp2001", "dmp"), default="cp2001")
    f.set_defaults(func=cmd_fit)

    v = sub.add_parser("render", help="render the video of one run, or of runs side by side")
    v.add_argument("logs", nargs="+", help="log.npz files written by cpsim run")
    v.add_argument("--out", required=True, help="video file (.mp4 or .gif)")
    v.add_argument("--side-by-side", action="store_true",
                   help="put the runs next to each other, each panel WIDTH x HEIGHT")
    _add_video_args(v)
    v.set_defaults(func=cmd_render)

    mt = sub.add_parser("metrics", help="recompute metrics.json from a saved log.npz")
    mt.add_argument("log", help="a log.npz written by cpsim run")
    mt.add_argument("--out", help="metrics file to write (default: print it)")
    mt.set_defaults(func=cmd_metrics)

    for name, mod, help_ in _EXTRA_COMMANDS:
        try:
            module = __import__(mod, fromlist=["add_parser"])
        except ImportError:
            continue
        module.add_parser(sub, name, help_)
    return p


#: Subcommands defined in their own modules: (name, module with add_parser(sub, name, help)).
_EXTRA_COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("dataset", "cpsim.reaching.cli", "write the synthetic reaching dataset (NPZ and CSV)"),
    ("reproduce", "cpsim.reaching.cli", "reproduce the paper's figures and numbers"),
    ("characters", "cpsim.characters.cli", "fit and classify drawn characters (ref. [8])"),
    ("classify", "cpsim.characters.cli", "classify demos by weight correlation against a "
     "library of class folders"),
    ("sweep", "cpsim.sweep.cli", "run a sweep of scenario variations on Dask"),
    ("bench", "cpsim.bench.cli", "run the benchmarks; print a table, write JSON"),
    ("robot", "cpsim.robots.cli", "list, check and import robots (docs/robots.md)"),
)


def _add_video_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--camera", help="front, side, three_quarter, closeup, left_eye, right_eye, "
                   "or free:AZIMUTH,ELEVATION,DISTANCE")
    p.add_argument("--width", type=int, help="frame width in pixels (even, 16-3840)")
    p.add_argument("--height", type=int, help="frame height in pixels (even, 16-2160)")
    p.add_argument("--fps", type=float)
    p.add_argument("--speed", type=float, help="playback speed (0.5 = slow motion)")
    p.add_argument("--gif", action="store_true", help="write a GIF instead of an MP4")
    p.add_argument("--quality", choices=("fast", "shadows", "mujoco"),
                   help="fast (default: no shadow, for speed), shadows (the key light's shadow, "
                   "about half the frame rate), mujoco (MuJoCo's defaults)")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    #: This process runs this command alone (the console script; not a caller passing argv).
    args.own_process = argv is None
    if not getattr(args, "command", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except CpsimError as e:
        sys.stderr.write(f"cpsim: error: {e}\n")
        return 2
    except OSError as e:
        sys.stderr.write(f"cpsim: error: {e.filename or ''}: {e.strerror or e}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("cpsim: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
