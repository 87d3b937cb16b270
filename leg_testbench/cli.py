"""The ``leg-testbench`` command line: run, describe, compare and optimise experiments on the rigs.

Exit codes: 0 success; 2 bad input (one line on stderr naming the problem and the valid choices);
1 the simulation failed (the recording is closed and summary.json says what happened).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from .errors import BadInput

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _parse_sets(items: list[str], flag: str = "--set") -> dict[str, str]:
    overrides: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise BadInput(f"{flag} expects KEY=VALUE, got {item!r}")
        overrides[key.strip()] = value.strip()
    return overrides


def _load_params(path: str) -> dict[str, Any]:
    file = Path(path)
    try:
        values = json.loads(file.read_text())
    except FileNotFoundError:
        raise BadInput(f"--params: file not found: {file}") from None
    except IsADirectoryError:
        raise BadInput(f"--params: {file} is a directory, not a JSON file") from None
    except UnicodeDecodeError:
        raise BadInput(f"--params: {file} is not a text (JSON) file") from None
    except PermissionError:
        raise BadInput(f"--params: {file} is not readable") from None
    except json.JSONDecodeError as exc:
        raise BadInput(f"--params: {file} is not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if isinstance(values, dict) and isinstance(values.get("params"), dict):
        values = values["params"]  # an optimiser's best.json may wrap the parameters
    if not isinstance(values, dict):
        raise BadInput(f"--params: {file} must hold a JSON object of parameter names to values")
    return values


def cmd_list(args: argparse.Namespace) -> int:
    from leg_testbench.controllers import controller_descriptions

    from .experiment import LEGACY_SLOT
    from .registry import experiment_names, get_experiment, get_rig, rig_names

    rigs = {name: get_rig(name).description for name in rig_names()}
    exps = {name: get_experiment(name) for name in experiment_names()}
    listing = {
        "rigs": [{"id": n, "description": d} for n, d in rigs.items()],
        "controllers": [{"id": n, "description": d} for n, d in controller_descriptions().items()],
        "experiments": [{"id": n, "rig": e.rig, "controller": e.controller, "description": e.description,
                         "slots": [s.name for s in (e.slots or (LEGACY_SLOT,))]} for n, e in exps.items()],
    }
    if args.json:
        print(json.dumps(listing, indent=2))
        return EXIT_OK
    width = max(len(x["id"]) for group in listing.values() for x in group)
    for title, group in listing.items():
        print(f"{title}:")
        for item in group:
            extra = f"  [rig {item['rig']}; slots {', '.join(item['slots'])}]" if "rig" in item else ""
            print(f"  {item['id']:<{width}}  {item['description']}{extra}")
    return EXIT_OK


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    overrides: dict[str, Any] = _load_params(args.params) if args.params else {}
    overrides.update(_parse_sets(args.set))
    return overrides


def cmd_run(args: argparse.Namespace) -> int:
    import time

    started = time.perf_counter()  # summary.json's wall_time_s: the whole command from here
    from . import controller_spec
    from .api import main_slot_name
    from .experiment import default_out_dir, format_timing, run_experiment
    from .registry import get_experiment

    experiment = get_experiment(args.experiment)
    overrides = _overrides(args)
    controllers = controller_spec.parse_assignments(args.controller, main_slot_name(experiment))
    out_dir = Path(args.out) if args.out else default_out_dir(experiment.name)
    show_progress = not args.quiet and sys.stderr.isatty()
    video = _video_request(args, experiment, overrides) if args.video else None  # bad options: before the run
    if not args.video and (args.camera or args.video_speed != 1.0 or args.video_size != "640x480"):
        raise BadInput("--camera, --video-speed and --video-size go with --video")
    summary = run_experiment(experiment, out_dir=out_dir, overrides=overrides, seed=args.seed,
                             duration=args.duration, rerun=not args.no_rerun, mcap=not args.no_mcap,
                             progress=show_progress, controllers=controllers, unique_out=not args.out,
                             warn=None if args.quiet else _warn, started=started)
    out_dir = Path(summary["out_dir"])
    if not args.quiet:
        print(f"{experiment.name}: {summary['status']}  sim {summary['sim_time_s']:.2f} s "
              f"(x{summary['realtime_factor']:.1f} real time) -> {out_dir}")
        for key, value in summary["metrics"].items():
            if isinstance(value, (dict, list)):  # tables (fitted parameter sets...) are for summary.json
                print(f"  {key} = ({len(value)} entries in summary.json)")
            else:
                print(f"  {key} = {value:.4g}" if isinstance(value, float) else f"  {key} = {value}")
        print(f"{experiment.name}: took {format_timing(summary)}")
    if summary["status"] == "interrupted":
        print(f"leg-testbench: {summary['message']}; summary.json and the recordings so far are in {out_dir}",
              file=sys.stderr)
        return 128 + _Signals.received
    if video is not None:  # a failed run gets its video too: it shows what went wrong
        from .video import render_in_subprocess

        try:
            code = render_in_subprocess(out_dir, progress=show_progress, quiet=args.quiet, **video)
        except BadInput as exc:  # after a failed run (nothing recorded yet...) its exit code wins
            if summary["status"] == "ok":
                raise
            print(f"leg-testbench: no video: {exc}", file=sys.stderr)
            code = EXIT_BAD_INPUT
        if code != EXIT_OK and summary["status"] == "ok":
            return code
    if summary["status"] != "ok":
        print(f"leg-testbench: simulation failed: {summary.get('message', summary['status'])}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _warn(line: str) -> None:
    print(f"leg-testbench: warning: {line}", file=sys.stderr)


def _video_request(args: argparse.Namespace, experiment=None, overrides=None) -> dict[str, Any]:
    """--video-speed, --video-size, --camera checked (and PyAV, a GL backend) before any work."""
    from . import video

    if experiment is not None and args.no_mcap:
        raise BadInput("--video is rendered from recording.mcap: leave out --no-mcap")
    size = video.parse_size(args.video_size)
    video.check_options(args.video_speed)
    video.check_av()
    if experiment is not None:
        video.check_camera(experiment, overrides, args.camera)
    backend = video.gl_backend() if experiment is not None else "probe"  # render: after its own checks
    return {"speed": args.video_speed, "size": size, "camera": args.camera, "backend": backend}


def cmd_render(args: argparse.Namespace) -> int:
    from .video import render_in_subprocess

    return render_in_subprocess(Path(args.run_dir), args.out, progress=not args.quiet and sys.stderr.isatty(),
                                quiet=args.quiet, **_video_request(args))


def _video_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video-speed", type=float, default=1.0, metavar="X",
                   help="playback speed: 1 real time (default), 0.25 four times slower, 2 twice as fast; "
                        "frames = round(sim duration x 30 fps / X)")
    p.add_argument("--video-size", default="640x480", metavar="WxH", help="frame size in pixels, even numbers "
                   "(default 640x480)")
    p.add_argument("--camera", metavar="NAME", help="a camera of the model (default: a side view that follows "
                   "the rig, the treadmill in sight)")


def cmd_describe(args: argparse.Namespace) -> int:
    from .api import describe

    info = describe(args.experiment, _parse_sets(args.set))
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return EXIT_OK
    print(f"{info['experiment']}  [rig {info['rig']}]  {info['description']}")
    print(f"  default duration {info['duration_s']:g} s" + (f"; cost metric {info['cost_metric']}" if info["cost_metric"] else ""))
    print("parameters (--set KEY=VALUE):")
    for p in info["parameters"]:
        bounds = f" [{p.get('low')}, {p.get('high')}]" if "low" in p or "high" in p else ""
        choices = f" one of {p['choices']}" if "choices" in p else ""
        unit = f" {p['unit']}" if p["unit"] else ""
        print(f"  {p['name']} = {p['default']!r}{unit}{bounds}{choices}  ({p['scope']}) {p['description']}")

    def limits(s):
        lo, hi = s["low"], s["high"]
        return f" [{lo:g}, {hi:g}]" if lo is not None and hi is not None else ""

    print("controller slots (--controller [SLOT=]SPEC):")
    for slot in info["slots"]:
        print(f"  {slot['name']}{' (main)' if slot['main'] else ''}: period {slot['period_s']:g} s  {slot['description']}")
        print("    reads:  " + ", ".join(f"{s['name']} [{s['unit']}]" for s in slot["sensors"]))
        print("    writes: " + ", ".join(f"{a['name']} [{a['unit']}]{limits(a)}" for a in slot["actuators"]))
    if info["inputs"]:
        print("protocol inputs (entries of y):")
        for i in info["inputs"]:
            print(f"  {i['name']} [{i['unit']}] {i.get('description', '')}")
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare
    from .experiment import default_out_dir

    out_dir = Path(args.out) if args.out else default_out_dir(f"compare-{args.experiment}")
    report = compare(args.experiment, args.controller, seeds=args.seeds, workers=args.workers,
                     overrides=_overrides(args), duration=args.duration, out_dir=out_dir,
                     progress=not args.quiet and sys.stderr.isatty())
    if not args.quiet:
        print(report["table"])
        print(f"-> {out_dir}")
    return EXIT_OK


def cmd_optimize(args: argparse.Namespace) -> int:
    from .optimize.backends import require_ray
    from .optimize.base import FAILED_COST
    from .optimize.campaign import Campaign

    if args.backend == "ray":
        require_ray()  # before a campaign directory is made

    if args.resume:
        campaign = Campaign.resume(Path(args.resume))
    else:
        from .registry import get_experiment

        from .experiment import default_out_dir
        from .optimize.campaign import campaign_config

        if not args.experiment:
            raise BadInput("optimize needs an EXPERIMENT (or --resume DIR)")
        experiment = get_experiment(args.experiment)
        config = campaign_config(experiment, optimizer=args.optimizer, population=args.population,
                                 generations=args.generations, seed=args.seed, fixed=_parse_sets(args.set),
                                 duration=args.duration, timeout=args.timeout, repeats=args.repeats,
                                 options=_parse_sets(args.option, flag="--option"))
        out_dir = Path(args.out) if args.out else default_out_dir(f"optimize-{experiment.name}")
        campaign = Campaign.create(out_dir, config)
    from .errors import Interrupted

    try:
        best = campaign.run(workers=args.workers, backend=args.backend, address=args.address,
                            progress=not args.quiet and sys.stderr.isatty())
    except Interrupted as stop:
        import signal

        print(f"leg-testbench: interrupted by {signal.Signals(stop.signum).name}; finished evaluations are in "
              f"{campaign.out_dir}; go on with: leg-testbench optimize --resume {campaign.out_dir}", file=sys.stderr)
        return 128 + stop.signum
    if not best["params"] or not best["cost"] < FAILED_COST:
        print(f"leg-testbench: no evaluation of the campaign succeeded ({campaign.failure_summary()}); "
              f"see {campaign.out_dir / 'evaluations.jsonl'}", file=sys.stderr)
        return EXIT_FAILED
    if not args.quiet:
        print(f"best {best['cost_metric']} = {best['cost']:.6g} after {best['generation']} generations -> "
              f"{campaign.out_dir / 'best.json'}")
        for key, value in best["params"].items():
            print(f"  {key} = {value:.6g}")
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    from .registry import get_rig, rig_names

    from .bench import bench_optimizer, bench_rig
    from .experiment import check_duration

    if args.optimizer:
        figures = bench_optimizer(duration=args.duration or 2.0)
        print(json.dumps({"optimizer": figures}, indent=2) if args.json
              else "\n".join(["optimizer:"] + [f"  {k:<28} {v:10.3f}" for k, v in figures.items()]))
        return EXIT_OK
    names = [args.rig] if args.rig else list(rig_names())
    for name in names:
        get_rig(name)  # unknown rig -> bad input before any timing
    check_duration(args.duration)
    results = {name: bench_rig(name, duration=args.duration) for name in names}
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for name, figures in results.items():
            print(f"{name}:")
            for key, value in figures.items():
                print(f"  {key:<30} {value:10.3f}")
        print(BENCH_LEGEND)
    return EXIT_OK


BENCH_LEGEND = (
    "legend: *_us_per_step = CPU µs of this process per physics step (bare: mj_step alone on the run's "
    "own states; controller: + sensors, devices, controller; recording: + Rerun and MCAP); controller_vs_bare = "
    "bare/controller (1 = control is free, 0.5 = it costs as much as the physics); recording_vs_none "
    "= controller/recording; *_spread = (worst - best)/best of the repeats; *_per_tick = µs per control "
    "tick; evaluations_per_hour_per_core = one campaign evaluation at its default duration.")


def cmd_view(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if not path.is_file():
        raise BadInput(f"recording not found: {path}")
    if path.suffix != ".rrd":
        raise BadInput(f"view opens Rerun recordings (.rrd), got {path.name}")
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not os.path.exists(exe):
        raise BadInput("the Rerun viewer (rerun) is not installed; pip install rerun-sdk")
    return subprocess.call([exe, str(path)])


EXAMPLES = {
    "list": ["leg-testbench list", "leg-testbench list --json"],
    "run": ["leg-testbench run int2bot-squat --out runs/sq",
            "leg-testbench run int2bot-squat --set frequency_hz=0.8 --duration 5 --seed 1",
            "leg-testbench run int2bot-squat --controller my_pd.py:SquatPD --out runs/mine"],
    "describe": ["leg-testbench describe coman-walk", "leg-testbench describe coman-walk --set mode=3d --json"],
    "compare": ["leg-testbench compare int2bot-squat --controller default --controller my_pd.py:SquatPD "
                "--seeds 5 --workers 2 --out runs/cmp"],
    "optimize": ["leg-testbench optimize int2bot-squat --optimizer pso --population 6 --generations 3 "
                 "--workers 2 --out runs/opt",
                 "leg-testbench optimize --resume runs/opt",
                 "leg-testbench run int2bot-squat --params runs/opt/best.json"],
    "bench": ["leg-testbench bench --rig int2bot", "leg-testbench bench --json", "leg-testbench bench --optimizer"],
    "view": ["leg-testbench view runs/sq/recording.rrd"],
    "render": ["leg-testbench render runs/sq",
               "leg-testbench render runs/sq --video-speed 0.25 --out runs/sq/slow.mp4",
               "leg-testbench run int2bot-squat --duration 5 --video --out runs/sq"],
}

BENCH_FIGURES = """figures (ratios are measured in one process, on the same model, in the process's CPU
time, so that other work on the machine does not distort them):
  bare_us_per_step        a bare mj_step loop replaying the bench run's own trajectory (the limit)
  controller_us_per_step  the runner with sensors, devices and the rig's shipped controller
  controller_vs_bare      bare / controller: 1.0 would be free control, 0.5 = control costs as much as physics
  recording_us_per_step   the same with both recorders (Rerun and MCAP) at 100 Hz
  recording_vs_none       without / with recording: 1.0 = recording is free
  realtime_factor         simulated / wall time of the bench run with recording
  sensors_us_per_tick, controller_us_per_tick   where a control tick's time goes
  *_spread                (worst - best) / best of the repeats (each timing is warmed up, then repeated)
  evaluations_per_hour_per_core   one evaluation of the rig's campaign experiment at its default
                          duration, as optimize runs it (rigs with a campaign experiment)"""


def _sub(sub, name: str, help: str, description: str | None = None, epilog: str = "") -> argparse.ArgumentParser:
    examples = "examples:\n" + "\n".join(f"  {line}" for line in EXAMPLES[name])
    return sub.add_parser(name, help=help, description=description or help,
                          epilog=(epilog + "\n\n" if epilog else "") + examples,
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="leg-testbench", description="Run, describe, compare, optimise and benchmark experiments on the "
                                          "leg_testbench rigs (MuJoCo, headless).",
        epilog="exit codes: 0 ok; 2 bad input (one line naming the problem); 1 the simulation failed "
               "(summary.json says how; the recordings are readable); 128+N a signal N stopped it.\n"
               "each command's --help ends with examples.", formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"leg-testbench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = _sub(sub, "list", "rigs, controllers, experiments, one line each")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_list)

    p = _sub(sub, "run", "run an experiment headless: summary.json, recordings (.rrd, .mcap) and plots",
             epilog="exit 0 ok, 1 the simulation failed (status in summary.json: diverged, safety_stop, "
                    "controller_error, ...), 2 bad input.")
    p.add_argument("experiment", help="experiment name (leg-testbench list)")
    p.add_argument("--out", help="output directory (default runs/<experiment>-<timestamp>, never shared)")
    p.add_argument("--duration", type=float, help="simulated seconds (default: the experiment's)")
    p.add_argument("--seed", type=int, default=0, help="random seed: the same seed gives the same metrics (default 0)")
    p.add_argument("--params", help="JSON object of parameter values (e.g. an optimiser's best.json)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter (after --params)")
    p.add_argument("--controller", action="append", default=[], metavar="[SLOT=]SPEC",
                   help="your controller for the main slot (or SLOT=SPEC for a named one): path/to/file.py:NAME, "
                        "package.module:NAME or 'default'; repeat for several slots (see describe)")
    p.add_argument("--no-mcap", action="store_true", help="write no recording.mcap (Foxglove)")
    p.add_argument("--no-rerun", action="store_true", help="write no recording.rrd (Rerun)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors (no progress bar, no metrics)")
    p.add_argument("--video", action="store_true", help="also write recording.mp4 (H.264, 30 fps; "
                   "pip install 'leg-testbench[video]'); see leg-testbench render")
    _video_options(p)
    p.set_defaults(func=cmd_run)

    p = _sub(sub, "describe", "an experiment's parameters, controller slots, their signals and limits")
    p.add_argument("experiment", help="experiment name (leg-testbench list)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="describe the experiment with this parameter set (slots may depend on it)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_describe)

    p = _sub(sub, "compare", "several controllers on the same seeds, side by side (compare.json, compare.png)")
    p.add_argument("experiment", help="experiment name (leg-testbench list)")
    p.add_argument("--controller", action="append", default=[], metavar="[SLOT=]SPEC[,SLOT=SPEC]",
                   help="one controller set to compare ('default' is the shipped one); give two or more")
    p.add_argument("--seeds", type=int, default=5, help="run seeds 0..N-1 for each controller (default 5)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (local processes)")
    p.add_argument("--duration", type=float, help="simulated seconds per run (default: the experiment's)")
    p.add_argument("--params", help="JSON object of parameter values for every run")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="parameter for every run")
    p.add_argument("--out", help="output directory (default runs/compare-<experiment>-<timestamp>)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_compare)

    p = _sub(sub, "optimize", "optimise an experiment's tunable parameters (PSO, BBO, CMA-ES); resumable",
             epilog="a campaign directory holds campaign.json, evaluations.jsonl, history.jsonl, checkpoint.json, "
                    "best.json and convergence.png.")
    p.add_argument("experiment", nargs="?", help="experiment (not needed with --resume)")
    p.add_argument("--optimizer", choices=("pso", "bbo", "cmaes"), default="pso", help="the optimiser (default pso)")
    p.add_argument("--population", type=int, default=None, help="candidates per generation (default: the optimiser's)")
    p.add_argument("--generations", type=int, default=20, help="generations to run (default 20)")
    p.add_argument("--workers", type=int, default=1, help="parallel evaluations (local processes or Ray tasks)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where evaluations run: local processes, or Ray (pip install '.[ray]')")
    p.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    p.add_argument("--resume", metavar="DIR", help="continue the campaign in DIR")
    p.add_argument("--out", help="campaign directory (default runs/optimize-<experiment>-<timestamp>)")
    p.add_argument("--seed", type=int, default=0, help="the optimiser's and every evaluation's seed (default 0)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed parameter for every evaluation")
    p.add_argument("--duration", type=float, help="simulated seconds per evaluation (default: the experiment's)")
    p.add_argument("--timeout", type=float, help="wall-clock seconds per evaluation before it counts as failed")
    p.add_argument("--repeats", type=int, default=1, help="runs per candidate on seeds SEED, SEED+1, ...; its cost "
                   "is the worst of them (a walker chosen for one lucky noise draw falls on the next; default 1)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="optimiser setting, e.g. sigma0=0.05 (CMA-ES's initial step as a fraction of each range), "
                        "neighbours=10 (PSO), elites=2, mutation=0.04 (BBO)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_optimize)

    p = _sub(sub, "bench", "overhead ratios of controller and recording vs bare physics", epilog=BENCH_FIGURES)
    p.add_argument("--rig", help="one rig (default: every rig)")
    p.add_argument("--optimizer", action="store_true", help="evaluations/s with 1 and 2 workers (and Ray)")
    p.add_argument("--json", action="store_true", help="print one JSON object keyed by rig")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds per timing (default: the bench experiment's own duration)")
    p.set_defaults(func=cmd_bench)

    p = _sub(sub, "render", "make recording.mp4 for a finished run from its recorded trajectory (headless)",
             epilog="the model is rebuilt from summary.json, the motion read from recording.mcap (100 Hz, "
                    "interpolated); H.264 at 30 fps, frame k shows sim time k x speed / 30 s. Needs PyAV "
                    "(pip install 'leg-testbench[video]') and EGL or OSMesa (MUJOCO_GL). exit 2: bad input.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (summary.json, recording.mcap)")
    p.add_argument("--out", help="the video file (default RUN_DIR/recording.mp4)")
    _video_options(p)
    p.add_argument("--quiet", action="store_true", help="print nothing but errors (no progress bar)")
    p.set_defaults(func=cmd_render)

    p = _sub(sub, "view", "open the Rerun viewer on a recording (needs a display)")
    p.add_argument("file", help="a recording.rrd")
    p.set_defaults(func=cmd_view)
    return parser


class _Signals:
    """SIGINT and SIGTERM become an exception at the next Python line, so a run stops the way a
    failure does (recordings closed, summary.json written) instead of dying mid-write."""

    received = 0

    def __enter__(self):
        import signal

        self._previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        for s in self._previous:
            signal.signal(s, self._raise)
        return self

    def _raise(self, signum, frame):
        from .errors import Interrupted

        _Signals.received = signum
        raise Interrupted(signum)

    def __exit__(self, *exc):
        import signal

        for s, handler in self._previous.items():
            signal.signal(s, handler)
        return False


def main(argv: list[str] | None = None) -> int:
    from .errors import Interrupted

    args = build_parser().parse_args(argv)
    try:
        with _Signals():
            return args.func(args)
    except Interrupted as stop:  # before or after the simulation (setup, plots): nothing to keep
        import signal

        print(f"leg-testbench: interrupted by {signal.Signals(stop.signum).name}", file=sys.stderr)
        return 128 + stop.signum
    except BadInput as exc:
        print(f"leg-testbench: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into head, less, ...: stop quietly
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
