"""The ``workbench`` command.

Examples::

    workbench simulate --preset consistent --controller pid --reference pulse --t-end 40 \\
        --out run.csv --plot run.png
    workbench simulate --params my_rig.toml --reference sine --omega 0.5 --out sine.csv
    workbench simulate --controller positional --kp 1200 --reference pulse --amplitude 0.1 \
        --bias -0.05 --period 8 --out run.csv --plot run.svg
    workbench simulate --controller-file my_controller.toml --out run.csv
    workbench params --preset paper --out paper.toml
    workbench calibrate data.csv --param C --bracket 0.3 1.0 --plot fit.png
    workbench calibrate data.csv --param C --param mass --param Fdf --bound mass 0.2 2
    workbench sweep spec.toml --out results.csv --engine local --workers 2
    workbench sweep --example > spec.toml
    workbench sweep spec.toml --out results.csv --allow-module mypkg.factories
    workbench calibrate data.csv --controller positional --kp 1300 --plot fit.pdf
    workbench export controller --controller cascade --out rig/
    workbench export fmu --preset consistent --out servo.fmu

The controllers by name (``--controller``, ``--kp/--ki/--kd``) and from a TOML file
(``--controller-file``) are those of :mod:`workbench.controllers.registry`; ``calibrate``
replays the record with the controller the rig ran (default the Table 4 PID). A figure is
written only where ``--plot`` says, in the format its extension names (.png, .svg, .pdf).

A sweep specification names controllers and references from the workbench's catalogues; a
``"module:factory"`` controller imports that module, which **runs its code**, so ``sweep``
refuses it unless the module is named with ``--allow-module`` (repeatable; the standard library
and the workbench itself are refused even then, see :mod:`workbench.ensemble.config`).

Every problem is reported as one line on stderr (``--debug``, before the command, shows the
traceback as well). Exit status: 0 done; 2 bad arguments, unreadable files, invalid parameters
or no rest state; 1 a simulation that left the physical state space, a sweep in which no run
finished (the results are written all the same; the line names the first failure), or an
internal error; 130 interrupted (Ctrl-C, also while the command is still starting); 143
terminated (SIGTERM).

Arguments are checked before any work: numbers and their ranges, the run's size, the input files,
and every output destination (its folder exists and takes new files, the name fits the file
system, it is not a folder or a special file, and it is not the same file as an input or
another output, also through hard or symbolic links).

Outputs are written to a temporary name in the destination folder and renamed, so a failed or
interrupted run never leaves a partial file or clobbers an existing one. A replaced file keeps
its permission bits; a symbolic link is written through (the file it points to is replaced,
the link stays a link); ``/dev/null`` is accepted as an output and written to directly; other
special files are refused (see :mod:`workbench._io`).
"""
from __future__ import annotations

import argparse
import inspect
import math
import os
import re
import signal
import sys
import threading

__all__ = ["main", "CLIError", "CLIFailure", "T_END_MAX", "TS_MAX", "MAX_RECORDED", "MAX_STEPS",
           "STDOUT", "PLOT_FORMATS"]

#: The --out value that means standard output.
STDOUT = "-"
#: Figure formats --plot writes, by the file's extension.
PLOT_FORMATS = ("png", "svg", "pdf")

#: Longest simulated time [s] the command runs: one day.
T_END_MAX = 86400.0
#: Longest sample time [s].
TS_MAX = 0.1
#: Most samples one run may record (about 0.8 GB of memory with a plot, 110-190 MB of CSV).
MAX_RECORDED = 1_000_000
#: Most samples one run may simulate (t_end / Ts; about ten minutes of computing).
MAX_STEPS = 100_000_000
#: Measured peak memory per recorded sample [bytes]: result and CSV text, and with a plot.
_BYTES_PER_SAMPLE, _BYTES_PER_PLOTTED_SAMPLE = 420, 800

_EPILOG = """\
outputs: written to a temporary name and renamed, so a failed or interrupted run leaves no
partial file; a replaced file keeps its permission bits; a symbolic link is written through
(its target is replaced, the link stays); /dev/null is accepted; folders and other special
files are refused, and so is an output that is the same file as an input or another output.
exit status: 0 done, 2 bad input, 1 simulation failed (sweep: no run finished, the results
written all the same) or internal error, 130 Ctrl-C, 143 SIGTERM.
"""


class CLIError(Exception):
    """A user error: reported as one line, exit status 2."""


class CLIFailure(Exception):
    """The work ran but did not succeed (a sweep in which no run finished): one line, exit
    status 1."""


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanup (``finally``) runs."""


#: Negative numbers as values, exponents and inf/nan included (argparse's own matcher takes
#: only ``-1`` and ``-1.5``, so ``--ts -1e-3`` read as an option).
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kw):
        kw.setdefault("epilog", _EPILOG)
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kw)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # one line instead of usage + message
        raise CLIError(f"{message} (see: {self.prog} --help)")


def _build_parser():
    from . import __version__
    ap = _Parser(prog="workbench", description="Pneumatic rodless-cylinder servo workbench.")
    ap.add_argument("--debug", action="store_true",
                    help="show the traceback of an error as well")
    ap.add_argument("--version", action="version", version=f"workbench {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    debug = dict(action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    s = sub.add_parser("simulate", help="run the nonlinear closed loop and write a CSV",
                       description="Run the nonlinear closed loop from the operating point at "
                                   "--y0 and write the run as CSV (and a figure with --plot).")
    s.add_argument("--debug", **debug)              # also after the command
    s.add_argument("--preset", choices=("consistent", "paper"), default="consistent",
                   help="parameter preset (default: consistent)")
    s.add_argument("--params", help="TOML parameter file (overrides --preset)")
    _add_controller_options(s)
    s.add_argument("--reference", choices=("pulse", "sine", "step"), default="pulse",
                   help="reference: the paper's pulse (default), its sine, or a step")
    s.add_argument("--step-size", type=float, default=0.01,
                   help="step height [m]; the target y0 + step size must be inside the stroke")
    s.add_argument("--amplitude", type=float,
                   help="pulse height [m] (default 0.18) or sine amplitude [m] (default 0.09)")
    s.add_argument("--period", type=float, default=20.0,
                   help="pulse period [s] (default 20)")
    s.add_argument("--width", type=float, default=50.0,
                   help="pulse width [%% of the period] (default 50)")
    s.add_argument("--delay", type=float, default=2.0,
                   help="pulse delay [s]: the first edge (default 2)")
    s.add_argument("--bias", type=float,
                   help="pulse bias [m] (default -0.09) or sine offset [m] (default 0)")
    s.add_argument("--omega", type=float, default=0.5,
                   help="sine frequency [rad/s], in (0, pi/Ts] (default 0.5)")
    s.add_argument("--t-end", type=float, default=40.0,
                   help=f"duration [s] (default 40), at most {T_END_MAX:g} (one day)")
    s.add_argument("--ts", type=float, default=1e-3,
                   help=f"sample time [s] (default 1e-3), in (0, {TS_MAX:g}]")
    s.add_argument("--y0", type=float, default=0.0,
                   help="start position [m] (default 0), inside the stroke")
    acc = s.add_mutually_exclusive_group()
    acc.add_argument("--accuracy", type=float, metavar="M",
                     help="budget on the position's integration error [m] (default 1e-6): "
                          "the RK4 substeps per sample are chosen to meet it")
    acc.add_argument("--nsub", type=int, metavar="N",
                     help="RK4 substeps per sample, fixed (instead of --accuracy)")
    s.add_argument("--record-every", type=int, default=1, metavar="N",
                   help=f"record every N-th sample (default 1); a run records at most "
                        f"{MAX_RECORDED} samples")
    s.add_argument("--out", required=True, help="CSV file to write (- for standard output)")
    s.add_argument("--plot", help=f"figure to write; its extension names the format "
                                  f"({', '.join(PLOT_FORMATS)})")
    p = sub.add_parser("params", help="write a preset's parameters as TOML",
                       description="Write a parameter preset as TOML (SI units, absolute "
                                   "pressures, one table per group), to edit and use with "
                                   "--params.")
    p.add_argument("--debug", **debug)
    p.add_argument("--preset", choices=("consistent", "paper"), default="consistent",
                   help="parameter preset (default: consistent)")
    p.add_argument("--out", required=True, help="TOML file to write (- for standard output)")
    _add_calibrate_parser(sub).add_argument("--debug", **debug)
    _add_sweep_parser(sub).add_argument("--debug", **debug)
    from .export._cli import add_parser as _add_export_parser
    _add_export_parser(sub, debug)
    return ap


# ---------------------------------------------------------------- files
def _os_text(exc: OSError) -> str:
    """One line for an OSError: 'path: what'."""
    what = exc.strerror or _first_line(exc)
    return f"{exc.filename}: {what}" if exc.filename else what


def _q(path) -> str:
    """A path for a message: as given, quoted when empty or with spaces at its ends."""
    text = os.fspath(path)
    return repr(text) if not text or text != text.strip() else text


def _input_file(option: str, path: str, what: str = "file") -> str:
    """Check an input file exists and is a regular file (a folder or a device is refused)."""
    import stat
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise CLIError(f"{option} {_q(path)}: no such file") from None
    except (OSError, ValueError) as exc:
        raise CLIError(f"{option} {_q(path)}: {getattr(exc, 'strerror', None) or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise CLIError(f"{option} {_q(path)}: is a folder, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise CLIError(f"{option} {_q(path)}: is not a regular file")
    return path


def _same_file(a: str, b: str) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def _check_files(outputs, inputs=()) -> None:
    """Check each output destination (``(option, path)``) before any work, and that no output
    is the same file as an input or another output."""
    from ._io import is_null_device, probe_destination
    outputs = [(o, p) for o, p in outputs if p != STDOUT]
    for option, path in outputs:
        try:
            probe_destination(path)
        except OSError as exc:
            raise CLIError(f"{option} {_q(path)}: {exc.strerror or exc}") from None
    for i, (opt, path) in enumerate(outputs):
        if is_null_device(path):
            continue
        for opt2, path2 in list(inputs) + list(outputs[i + 1:]):
            if _same_file(path, path2):
                names = path if path == path2 else f"{path} and {path2}"
                kind = "an input" if (opt2, path2) in inputs else "another output"
                raise CLIError(f"{opt} and {opt2} are the same file ({names}): the output "
                               f"would replace {kind}")


def _load_params(args):
    import workbench as wb
    if args.params is not None:
        _input_file("--params", args.params, "parameter file")
        return wb.ServoParams.load(args.params)
    return wb.ServoParams.preset(args.preset)


# ---------------------------------------------------------------- controllers and figures
def _add_controller_options(parser) -> None:
    from .controllers.registry import entries
    catalogue = entries()                 # the controller catalogue, registered ones included
    names = ", ".join(f"{e.name} ({e.description})" for e in catalogue)
    parser.add_argument("--controller", choices=tuple(e.name for e in catalogue), default="pid",
                        metavar="NAME",
                        help=f"controller (default: pid): {names}")
    parser.add_argument("--kp", type=float, help="proportional gain, replacing the preset's "
                                                 "(its unit is the controller's: V/m for the "
                                                 "PIDs, N/m for the cascade)")
    parser.add_argument("--ki", type=float, help="integral gain, replacing the preset's")
    parser.add_argument("--kd", type=float, help="derivative gain, replacing the preset's")
    parser.add_argument("--controller-file", metavar="TOML",
                        help="controller from a TOML file with a [controller] table "
                             "(type = NAME or a class name, and its arguments); overrides "
                             "--controller")


def _controller(args, params):
    """The controller the options name, built for `params`; a CLIError names what is wrong."""
    from ._checks import number
    from .controllers import registry
    gains = {k: number(k, getattr(args, k)) for k in ("kp", "ki", "kd")
             if getattr(args, k) is not None}
    try:
        if args.controller_file is not None:
            if gains:
                raise CLIError("--kp/--ki/--kd go with --controller; put the gains in the "
                               "--controller-file instead")
            return registry.load(args.controller_file, params), args.controller_file
        return registry.make(args.controller, params, **gains), args.controller
    except TypeError as exc:
        raise CLIError(_first_line(exc)) from None


def _plot_format(option: str, path: str) -> str:
    """The figure format named by `path`'s extension (PNG to the null device), or a CLIError
    listing the formats."""
    from ._io import is_null_device
    if is_null_device(path):
        return "png"
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in PLOT_FORMATS:
        raise CLIError(f"{option} {_q(path)}: the extension names the figure format; use one "
                       f"of {', '.join('.' + f for f in PLOT_FORMATS)}")
    return ext


# ---------------------------------------------------------------- simulate


def _supports_record_every() -> bool:
    import workbench as wb
    try:
        return "record_every" in inspect.signature(wb.simulate).parameters
    except (TypeError, ValueError):
        return False


def _check_numbers(args) -> dict:
    """The numeric options, checked (ranges that need no parameters)."""
    from ._checks import integer, number
    t_end = number("t_end", args.t_end, "s", positive=True)
    if t_end > T_END_MAX:
        raise CLIError(f"t_end must be <= {T_END_MAX:g} s (one day of simulated time), "
                       f"got {t_end:g}")
    Ts = number("Ts", args.ts, "s", positive=True)
    if Ts > TS_MAX:
        raise CLIError(f"Ts must be <= {TS_MAX:g} s, got {Ts:g}")
    y0 = number("y0", args.y0, "m")
    step_size = number("step_size", args.step_size, "m")
    omega = number("omega", args.omega, "rad/s", positive=True)
    if omega > math.pi / Ts:
        raise CLIError(f"omega must be <= pi/Ts = {math.pi / Ts:.6g} rad/s (the sampling's "
                       f"Nyquist frequency), got {omega:g}")
    record_every = integer("record_every", args.record_every, minimum=1)
    step = {}
    if getattr(args, "nsub", None) is not None:
        step["nsub"] = integer("nsub", args.nsub, minimum=1)
    if getattr(args, "accuracy", None) is not None:
        step["accuracy"] = number("accuracy", args.accuracy, "m", positive=True)
    return dict(t_end=t_end, Ts=Ts, y0=y0, step_size=step_size, omega=omega,
                record_every=record_every, step=step)


def _check_size(t_end: float, Ts: float, record_every: int, plot: bool = False) -> int:
    """The number of samples the run records; refuse a run beyond the budgets."""
    steps = math.floor(t_end / Ts + 1e-9) + 1
    if steps > MAX_STEPS:
        raise CLIError(f"the run would simulate {steps} samples (t_end {t_end:g} s / Ts "
                       f"{Ts:g} s), more than the {MAX_STEPS} this command runs: use a shorter "
                       f"--t-end (at most {(MAX_STEPS - 1) * Ts:g} s at this Ts) or a longer --ts")
    if record_every > steps:
        raise CLIError(f"record_every must be an integer <= {steps} (the run's sample count), "
                       f"got {record_every}")
    recorded = -(-steps // record_every)
    if recorded > MAX_RECORDED:
        need = -(-steps // MAX_RECORDED)
        size = recorded * (_BYTES_PER_PLOTTED_SAMPLE if plot else _BYTES_PER_SAMPLE) / 1e9
        way = (f" or --record-every {need}" if _supports_record_every() else
               "; this simulator cannot record every N-th sample")
        raise CLIError(f"the run would record {recorded} samples (t_end {t_end:g} s / Ts "
                       f"{Ts:g} s{f' / record_every {record_every}' if record_every > 1 else ''}"
                       f", about {size:.2g} GB of memory), more than the budget of "
                       f"{MAX_RECORDED}: use a shorter --t-end (at most "
                       f"{(MAX_RECORDED * record_every - 1) * Ts:g} s at this Ts){way}")
    if record_every != 1 and not _supports_record_every():
        raise CLIError("--record-every needs workbench.simulate(record_every=...), which this "
                       "version of the simulator does not have: leave it at 1")
    return recorded


def _reference(args, nums, params):
    """The reference, checked to stay inside the stroke."""
    import workbench as wb
    y_max = params.y_max
    stroke = f"the stroke [-{y_max:g}, {y_max:g}] m of these parameters"
    if args.reference == "pulse":
        ref = wb.reference.pulse(
            period=args.period, width=args.width, delay=args.delay,
            amplitude=0.18 if args.amplitude is None else args.amplitude,
            bias=-0.09 if args.bias is None else args.bias)
        s = ref.settings
        lo, hi = sorted((s["bias"], s["bias"] + s["amplitude"]))
    elif args.reference == "sine":
        ref = wb.reference.sine(omega=nums["omega"],
                                amplitude=0.09 if args.amplitude is None else args.amplitude,
                                offset=0.0 if args.bias is None else args.bias)
        s = ref.settings
        lo, hi = s["offset"] - abs(s["amplitude"]), s["offset"] + abs(s["amplitude"])
    else:
        target = nums["y0"] + nums["step_size"]
        if not abs(target) <= y_max:
            raise CLIError(f"the step target y0 + step_size = {target:g} m is outside {stroke} "
                           f"(--step-size {nums['step_size']:g} from --y0 {nums['y0']:g})")
        return wb.reference.step(target, initial=nums["y0"])
    if lo < -y_max or hi > y_max:
        raise CLIError(f"the {args.reference} reference runs from {lo:g} to {hi:g} m, outside "
                       f"{stroke}")
    return ref


def _simulate(args) -> str:
    import workbench as wb
    from workbench import metrics
    from workbench._io import atomic_write_bytes
    from workbench.plotting import figure_bytes
    nums = _check_numbers(args)
    outputs = [("--out", args.out)] + ([("--plot", args.plot)] if args.plot is not None else [])
    inputs = [("--params", args.params)] if args.params is not None else []
    if args.params is not None:
        _input_file("--params", args.params, "parameter file")
    if args.controller_file is not None:
        _input_file("--controller-file", args.controller_file, "controller file")
        inputs.append(("--controller-file", args.controller_file))
    _check_files(outputs, inputs)
    fmt = _plot_format("--plot", args.plot) if args.plot is not None else None
    params = _load_params(args)
    y0 = nums["y0"]
    if not abs(y0) < params.y_max:
        raise CLIError(f"y0 must be inside the stroke (-{params.y_max:g}, {params.y_max:g}) m, "
                       f"got {y0:g}")
    ref = _reference(args, nums, params)
    _check_size(nums["t_end"], nums["Ts"], nums["record_every"], args.plot is not None)
    controller, cname = _controller(args, params)
    op = wb.operating_point(params, y0)
    extra = {} if nums["record_every"] == 1 else {"record_every": nums["record_every"]}
    res = wb.simulate(wb.Plant(params), controller, ref, nums["t_end"], x0=op.x,
                      Ts=nums["Ts"], **extra, **nums["step"])
    png = None
    if args.plot is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        axs = res.plot()
        name = args.preset if args.params is None else os.path.basename(args.params)
        axs[0].set_title(f"{cname}, {args.reference} reference, {name}")
        png = figure_bytes(axs[0].figure, fmt)       # no dates or versions in the file
        plt.close(axs[0].figure)
    if args.out == STDOUT:
        res._write(sys.stdout)
    else:
        res.to_csv(args.out)           # streamed to a temporary file, then renamed
    if png is not None:
        atomic_write_bytes(args.plot, png)
    dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else nums["Ts"]
    iae = metrics.iae(res.t, res.e, t_stop=float(res.t[-1]) + dt)   # each sample for dt
    where = "standard output" if args.out == STDOUT else args.out
    return (f"wrote {where} ({res.t.size} samples, IAE {iae:.4g} m s, "
            f"final |e| {abs(res.e[-1]) * 1e3:.3g} mm)" + (f" and {args.plot}" if png else ""))


def _params(args) -> str:
    import workbench as wb
    _check_files([("--out", args.out)])
    params = wb.ServoParams.preset(args.preset)
    if args.out == STDOUT:
        sys.stdout.write(params.to_toml())
        return f"wrote the {args.preset} preset to standard output"
    params.save(args.out)
    return f"wrote {args.out}"


# ---------------------------------------------------------------- calibrate
def _add_calibrate_parser(sub):
    c = sub.add_parser(
        "calibrate", help="calibrate model parameters against a measured record (CSV)",
        description="Replay a measured record (workbench.calibration's CSV format) on the "
                    "model and calibrate parameters: one by bisection on the paper's metric, "
                    "several by bounded least squares.")
    c.add_argument("data", help="measured-data CSV file")
    c.add_argument("--param", action="append", dest="fit", metavar="NAME",
                   help="parameter to calibrate (repeat for several; default C)")
    c.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="bisection bracket of a single parameter (default for C: 0.3 1.0)")
    c.add_argument("--bound", nargs=3, action="append", metavar=("NAME", "LO", "HI"),
                   help="least-squares bounds of one parameter (repeatable)")
    c.add_argument("--method", choices=("dichotomous", "signed", "lsq"),
                   help="bisection on the metric's slope (default for one parameter), on the "
                        "sign of the lead, or least squares (default for several)")
    c.add_argument("--tol", type=float, default=1e-3,
                   help="bisection: final bracket width (default 1e-3)")
    c.add_argument("--replay", choices=("closed", "open"), default="closed",
                   help="closed: the controller (--controller, default the Table 4 PID) "
                        "against the measured reference (default); open: the measured voltage")
    c.add_argument("--preset", choices=("consistent", "paper"), default="consistent",
                   help="parameter preset for everything not calibrated")
    c.add_argument("--params", help="TOML parameter file (overrides --preset)")
    c.add_argument("--stable-from", default="first_edge",
                   help="start of the stable part: 'first_edge' (default) or a time [s]")
    c.add_argument("--edge-skip", type=float, default=0.0,
                   help="also leave out this long [s] after every reference edge")
    c.add_argument("--plot",
                   help=f"comparison figure to write (none unless given); its extension "
                        f"names the format ({', '.join(PLOT_FORMATS)})")
    _add_controller_options(c)
    return c


def _calibrate(args) -> str:
    import workbench.calibration as cal
    from ._checks import number
    _input_file("data", args.data, "measured-data file")
    png = args.plot
    inputs = [("data", args.data)] + ([("--params", args.params)] if args.params else [])
    if args.params is not None:
        _input_file("--params", args.params, "parameter file")
    if args.controller_file is not None:
        _input_file("--controller-file", args.controller_file, "controller file")
        inputs.append(("--controller-file", args.controller_file))
    _check_files([("--plot", png)] if png is not None else [], inputs)
    if png is not None:
        _plot_format("--plot", png)
    number("tol", args.tol, positive=True)
    number("edge_skip", args.edge_skip, "s", nonneg=True)
    params = _load_params(args)
    names = args.fit or ["C"]
    method = args.method or ("dichotomous" if len(names) == 1 else "lsq")
    if method != "lsq" and len(names) != 1:
        raise CLIError(f"--method {method} calibrates one parameter, got {len(names)}: "
                       f"{', '.join(names)} (use --method lsq)")
    if method == "lsq" and args.bracket is not None:
        raise CLIError("--bracket is for bisection; give least-squares bounds with --bound")
    if method != "lsq" and args.bound:
        raise CLIError("--bound is for --method lsq; give the bisection interval with --bracket")
    for n in names:
        if n not in params.as_dict():
            raise CLIError(f"--param: unknown parameter {n!r}")
    if method != "lsq" and args.bracket is None and names[0] != "C":
        raise CLIError(f"--bracket LO HI is required to bisect {names[0]}")
    if args.bracket is not None:
        for v in args.bracket:
            number("bracket", v)
    stable_from = args.stable_from
    if stable_from != "first_edge":
        try:
            stable_from = float(stable_from)
        except ValueError:
            raise CLIError(f"--stable-from must be 'first_edge' or a time [s], got "
                           f"{args.stable_from!r}") from None
        number("stable_from", stable_from, "s", nonneg=True)
    bounds = {}
    for n, lo, hi in args.bound or ():
        try:
            bounds[n] = (number(f"--bound {n} LO", float(lo)), number(f"--bound {n} HI",
                                                                      float(hi)))
        except ValueError:
            raise CLIError(f"--bound {n}: LO and HI must be finite numbers, got {lo!r} {hi!r}") \
                from None
    controller, cname = _controller(args, params)
    data = cal.load_rig_csv(args.data, params=params)
    spec = cal.ReplaySpec(params=params, replay=args.replay, stable_from=stable_from,
                          edge_skip=args.edge_skip, controller=controller)
    if method == "lsq":
        fit = cal.fit_parameters(data, names, spec, bounds=bounds)
        lines = [f"{n} = {fit.values[n]:.6g} +/- {fit.std_ar1[n]:.2g}{_unit(n)}"
                 for n in names]
        lines.append(f"least squares: {fit.nfev} replays, {fit.message}")
        sim, metric = fit.sim, fit.metric
        title = "least squares: " + ", ".join(f"{n} = {fit.values[n]:.4g}" for n in names)
    else:
        name = names[0]
        bracket = tuple(args.bracket) if args.bracket is not None else (0.3, 1.0)
        b = cal.bisect(data, name, bracket, spec, tol=args.tol, method=method)
        lines = [f"{name} = {b.value:.6g}{_unit(name)}", b.summary()]
        sim, metric = b.sim, b.metric
        title = f"bisection: {name} = {b.value:.5g}"
    lines.append("metric: " + metric.summary())
    if png is not None:
        replay = f"{args.replay}-loop replay" + (f" ({cname})" if args.replay == "closed"
                                                 else "")
        cal.save_comparison(png, data, sim, metric,
                            title=f"{os.path.basename(args.data)}, {replay}, {title}")
        lines.append(f"wrote {png}")
    return "\n".join(lines)


def _unit(name: str) -> str:
    """The unit of a parameter after its value: `` [kg]``, `` (dimensionless)``."""
    import workbench as wb
    from ._checks import unit_label
    return unit_label(wb.ServoParams.describe(name)["unit"])


# ---------------------------------------------------------------- sweep
def _add_sweep_parser(sub):
    w = sub.add_parser(
        "sweep", help="run an ensemble (grid, Monte-Carlo, cases) from a TOML specification",
        description="Run every run of an ensemble specification (TOML; see --example and "
                    "workbench.ensemble) and write one row per run (inputs, metrics, status) "
                    "as CSV or Parquet. A specification names workbench controllers by "
                    "catalogue names (pid, rbf, positional, ..., IncrementalPID, "
                    "IncrementalPID.table4); a \"module:factory\" controller imports that "
                    "module, which RUNS ITS CODE, and is refused unless the module is named "
                    "with --allow-module. Exit status 1 when no run finished (the results are "
                    "written all the same).")
    w.add_argument("spec", nargs="?", help="TOML specification file")
    w.add_argument("--example", action="store_true",
                   help="print the shipped example specification and exit")
    w.add_argument("--out", help="results file to write (.csv or .parquet)")
    w.add_argument("--engine", default="local",
                   help="local (default: parallel on this machine), serial, threads, processes "
                        "or dask")
    w.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (with --engine dask; default: a local cluster)")
    w.add_argument("--workers", type=int, metavar="N",
                   help="threads or processes (default: the number of cores)")
    w.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: when stderr is a terminal)")
    w.add_argument("--allow-module", action="append", default=[], metavar="MODULE",
                   help="let the specification import MODULE for a \"MODULE:factory\" "
                        "controller (repeatable). Importing RUNS THE MODULE'S CODE: name only "
                        "modules you trust; standard-library modules are refused")
    return w


def _sweep(args) -> str:
    from .ensemble import ENGINES
    if args.example:
        if args.spec is not None or args.out is not None:
            raise CLIError("--example prints the example specification; give no spec or --out")
        from .ensemble.config import example_text
        return example_text().rstrip("\n")
    if args.spec is None:
        raise CLIError("a specification file is required (workbench sweep spec.toml --out "
                       "results.csv; workbench sweep --example prints one)")
    if args.out is None:
        raise CLIError("--out is required (a .csv or .parquet file)")
    if args.engine not in ENGINES:
        raise CLIError(f"--engine must be one of {', '.join(ENGINES)}, got {args.engine!r}")
    if args.scheduler is not None and args.engine != "dask":
        raise CLIError(f"--scheduler is for --engine dask, got --engine {args.engine}")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers must be >= 1, got {args.workers}")
    if args.engine == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise CLIError("--engine dask needs dask.distributed: pip install "
                           "'workbench[cluster]'") from None
    from .ensemble import run_ensemble
    from .ensemble.config import check_allow_modules, load_spec, spec_inputs
    from .ensemble.results import check_path
    try:
        allow = check_allow_modules(args.allow_module)
    except ValueError as exc:
        raise CLIError(f"--allow-module {str(exc).partition(': ')[2]}") from None
    _input_file("spec", args.spec, "specification file")
    try:
        check_path(args.out)
    except ValueError as exc:
        raise CLIError(f"--out {_q(args.out)}: {exc}") from None
    _check_files([("--out", args.out)], [("spec", args.spec)] + spec_inputs(args.spec))
    spec = load_spec(args.spec, allow_modules=allow)
    try:
        res = run_ensemble(spec, engine=args.engine, workers=args.workers,
                           scheduler=args.scheduler, progress=args.progress, out=args.out)
    except MemoryError:
        raise CLIFailure(f"out of memory: the results of {spec.n_runs} runs do not fit "
                         f"({_MEMORY_ADVICE['sweep']})") from None
    counts = res.frame["status"].value_counts()
    done = ", ".join(f"{int(counts[s])} {s}" for s in counts.index)
    e = res.engine
    line = (f"wrote {args.out} ({len(res.frame)} runs: {done}; {e['engine']} engine, "
            f"{e['workers']} workers, {e['seconds']:.1f} s)")
    if "ok" not in counts.index:
        first = res.frame.iloc[0]
        raise CLIFailure(f"no run finished ({done}); the first, run {int(first['run'])}: "
                         f"{first['status']}: {first['message']}; {line}")
    return line


# ---------------------------------------------------------------- entry point
def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


class _Signals:
    """SIGINT and SIGTERM raise in the main thread (KeyboardInterrupt, _Terminated), once: a
    second signal while the first unwinds is ignored so that cleanup finishes. The previous
    handlers come back on exit. Signals ignored by the parent (SIG_IGN) stay ignored.

    Python runs a signal handler between any two bytecodes of the main thread, also inside a
    finalizer (``__del__``, a weakref callback) that the garbage collector happens to run; an
    exception raised there is "ignored" (printed, then dropped), and the signal would be lost.
    ``sys.unraisablehook`` sees it: the signal is then sent again, and its handler runs at the
    next bytecode, outside the finalizer, so the run still stops."""

    def __init__(self):
        self.old = {}
        self.fired = False
        self.old_hook = None

    def _handler(self, signum, frame):
        f = frame
        while f is not None:    # inside the hook an exception would be dropped: later
            if f.f_code is _Signals._unraisable.__code__:
                self._send_later(signum)
                return
            f = f.f_back
        if self.fired:
            return
        self.fired = True
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise _Terminated(signum)

    @staticmethod
    def _send_later(signum):
        timer = threading.Timer(1e-3, os.kill, (os.getpid(), signum))
        timer.daemon = True
        timer.start()

    def _unraisable(self, unraisable):
        exc = unraisable.exc_value
        if self.fired and isinstance(exc, (KeyboardInterrupt, _Terminated)):
            # swallowed in a finalizer: deliver it again, from another thread a moment later.
            # Its handler may still run inside this hook (on a loaded machine the thread's
            # start can outlast the delay); it then sends it once more instead of raising.
            self.fired = False
            self._send_later(signal.SIGINT if isinstance(exc, KeyboardInterrupt)
                             else exc.args[0])
            return
        self.old_hook(unraisable)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                old = signal.getsignal(sig)
                if old is signal.SIG_IGN or old is None:
                    continue
                self.old[sig] = signal.signal(sig, self._handler)
            self.old_hook, sys.unraisablehook = sys.unraisablehook, self._unraisable
        return self

    def __exit__(self, *exc):
        for sig, old in self.old.items():
            signal.signal(sig, old)
        if self.old_hook is not None:
            sys.unraisablehook = self.old_hook
        return False


#: What needs less memory, per command (a MemoryError without a message of its own).
_MEMORY_ADVICE = dict(simulate="a shorter --t-end or --record-every N needs less",
                      calibrate="a shorter record needs less",
                      sweep="fewer runs need less: a smaller n, fewer grid values or cases")


def main(argv=None) -> int:
    """Entry point of the ``workbench`` command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv            # known before parsing, so parse errors show it too

    def fail(status: int, message: str) -> int:
        if debug:
            import traceback
            traceback.print_exc()
        try:
            print(f"workbench: {message}", file=sys.stderr)
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        return status

    args = None
    from .errors import SimulationError
    with _Signals():
        try:
            try:
                args = _build_parser().parse_args(argv)
            except SystemExit as exc:            # --help, --version
                return exc.code if isinstance(exc.code, int) else 0
            from .export._cli import run as _export
            msg = {"simulate": _simulate, "params": _params, "calibrate": _calibrate,
                   "sweep": _sweep, "export": _export}[args.command](args)
            # the summary goes to stderr when the data went to stdout
            to_stdout = getattr(args, "out", None) == STDOUT
            print(msg, file=sys.stderr if to_stdout else sys.stdout)
            sys.stdout.flush()
            return 0
        except BrokenPipeError:                  # `workbench simulate --out - | head`
            try:                                 # no second error when Python flushes stdout
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
            except (OSError, ValueError):
                pass
            return 141                           # 128 + SIGPIPE, as a shell tool would
        except KeyboardInterrupt:
            return fail(130, "interrupted")
        except _Terminated:
            return fail(143, "terminated")
        except CLIError as exc:
            return fail(2, f"error: {exc}")
        except CLIFailure as exc:
            return fail(1, f"error: {exc}")
        except SimulationError as exc:
            return fail(1, f"error: {_first_line(exc)} (no output written)")
        except MemoryError:
            why = _MEMORY_ADVICE.get(getattr(args, "command", None))
            return fail(1, f"error: out of memory{f' ({why})' if why else ''}")
        except OSError as exc:
            return fail(2, f"error: {_os_text(exc)}")
        except (ValueError, TypeError) as exc:   # ParameterError, RigDataError, ... included
            return fail(2, f"error: {_first_line(exc)}")
        except Exception as exc:
            return fail(1, f"internal error: {type(exc).__name__}: {_first_line(exc)} "
                           f"(run with --debug for the traceback)")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
