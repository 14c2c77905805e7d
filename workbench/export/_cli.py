"""The ``workbench export`` subcommands (built into :mod:`workbench.cli`'s parser).

Examples::

    workbench export controller --controller pid --out rig/            # rig/pid.h, rig/pid.c
    workbench export controller --controller cascade --name cascade --ts 1e-3 --out rig/
    workbench export controller --controller-file mine.toml --name mine --out rig/
    workbench export fmu --preset consistent --out servo.fmu
    workbench export fmu --params my_rig.toml --model-option friction=lugre --out lugre.fmu

Arguments and destinations are checked before any work (the rules of :mod:`workbench.cli`):
a bad value is one line on stderr and exit status 2.
"""
from __future__ import annotations

import os

__all__ = ["add_parser", "run"]


def add_parser(sub, debug: dict) -> None:
    """Add ``export controller`` and ``export fmu`` to the subparsers `sub`."""
    from ..cli import _add_controller_options
    e = sub.add_parser("export", help="export a controller as C99 or the model as an FMU",
                       description="Export a controller as portable C99 (<name>.h, <name>.c) "
                                   "or the servo model as an FMI 2.0 co-simulation FMU.")
    e.add_argument("--debug", **debug)
    esub = e.add_subparsers(dest="target", required=True, parser_class=sub._parser_class)
    c = esub.add_parser("controller", help="write a controller as <name>.h and <name>.c",
                        description="Write the controller (by name, with gains replaced, or "
                                    "from a TOML file) as dependency-free C99: <name>.h and "
                                    "<name>.c in the folder --out, generated from its "
                                    "compiled kernel.")
    c.add_argument("--debug", **debug)
    _add_controller_options(c)
    _add_params_options(c)
    c.add_argument("--name", help="C prefix of the exported names (default: the controller's "
                                  "name with - as _, or 'controller' for --controller-file)")
    c.add_argument("--ts", type=float, default=1e-3,
                   help="sample time [s] the parameters are packed for (default 1e-3)")
    c.add_argument("--out", required=True, help="existing folder to write the two files into")
    f = esub.add_parser("fmu", help="write the servo model as an FMI 2.0 co-simulation FMU",
                        description="Write the servo model (parameters, model options) as an "
                                    "FMI 2.0 co-simulation FMU with C sources and a binary for "
                                    "this platform (needs a C compiler unless --no-binary).")
    f.add_argument("--debug", **debug)
    _add_params_options(f)
    f.add_argument("--model-option", action="append", default=[], metavar="NAME=VALUE",
                   help="a model option (workbench.ModelOptions), e.g. friction=lugre, "
                        "spool=true; repeat for several")
    f.add_argument("--y0", type=float, default=0.0,
                   help="position [m] of the start state (the operating point there; default 0)")
    f.add_argument("--ts", type=float, default=1e-3,
                   help="sample time [s] of the loop inside fmi2DoStep (default 1e-3)")
    f.add_argument("--nsub", type=int, default=3, help="RK4 substeps per sample (default 3)")
    f.add_argument("--no-binary", action="store_true",
                   help="write a source-only FMU (no compiler needed)")
    f.add_argument("--out", required=True, help="the .fmu file to write")


def _add_params_options(parser) -> None:
    parser.add_argument("--preset", choices=("consistent", "paper"), default="consistent",
                        help="parameter preset (default: consistent)")
    parser.add_argument("--params", help="TOML parameter file (overrides --preset)")


def _model_options(items) -> dict:
    from ..cli import CLIError
    from ..options import ModelOptions
    out = {}
    bools = {"true": True, "false": False}
    fields = {f: type(getattr(ModelOptions(), f)) for f in ModelOptions().as_dict()}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or key not in fields:
            raise CLIError(f"--model-option {item!r}: give NAME=VALUE with NAME one of "
                           f"{', '.join(fields)}")
        if key in out:
            raise CLIError(f"--model-option {key} is given twice")
        value = value.strip()
        if fields[key] is bool:
            if value.lower() not in bools:
                raise CLIError(f"--model-option {key} must be true or false, got {value!r}")
            out[key] = bools[value.lower()]
        else:
            out[key] = value
    try:
        return ModelOptions.coerce(out)
    except (TypeError, ValueError) as exc:
        raise CLIError(f"--model-option: {exc}") from None


def run(args) -> str:
    """Run ``workbench export controller`` or ``workbench export fmu``."""
    return _controller(args) if args.target == "controller" else _fmu(args)


def _controller(args) -> str:
    from .._checks import number
    from ..cli import CLIError, _check_files, _controller as make_controller, _load_params, _q
    from .controller import check_name, controller_c
    Ts = number("Ts", args.ts, "s", positive=True)
    name = args.name
    if name is None:
        name = "controller" if args.controller_file is not None else \
            args.controller.replace("-", "_")
    try:
        name = check_name(name)
    except (TypeError, ValueError) as exc:
        raise CLIError(f"--name: {exc}") from None
    if not os.path.isdir(args.out):
        raise CLIError(f"--out {_q(args.out)}: not an existing folder (create it first)")
    files = [os.path.join(args.out, f"{name}{ext}") for ext in (".h", ".c")]
    inputs = [(o, p) for o, p in (("--params", args.params),
                                  ("--controller-file", args.controller_file)) if p]
    _check_files([("--out", p) for p in files], inputs)
    params = _load_params(args)
    ctrl, label = make_controller(args, params)
    h, c = controller_c(ctrl, name, args.out, Ts)
    return f"wrote {h} and {c} ({type(ctrl).__name__} {label!r}, Ts = {Ts:g} s)"


def _fmu(args) -> str:
    from .._checks import integer, number
    from ..cli import CLIError, _check_files, _load_params, _q
    from ._compile import NoCompilerError, find_compiler
    from .fmu import fmu
    if not args.out.endswith(".fmu"):
        raise CLIError(f"--out {_q(args.out)}: an FMU file ends in .fmu")
    Ts = number("Ts", args.ts, "s", positive=True)
    nsub = integer("nsub", args.nsub, minimum=1)
    y0 = number("y0", args.y0, "m")
    options = _model_options(args.model_option)
    try:
        import fmpy  # noqa: F401
    except ImportError:
        raise CLIError("writing an FMU needs FMPy: pip install 'workbench[export]'") from None
    if not args.no_binary and find_compiler() is None:
        raise CLIError("no C compiler found for the FMU's binary: install cc (gcc or clang), "
                       "set CC, or write a source-only FMU with --no-binary")
    _check_files([("--out", args.out)], [("--params", args.params)] if args.params else [])
    params = _load_params(args)
    try:
        path = fmu(params, options, args.out, y0=y0, Ts=Ts, nsub=nsub,
                   binary=not args.no_binary)
    except NoCompilerError as exc:           # pragma: no cover - checked above
        raise CLIError(str(exc)) from None
    kind = "source-only FMU" if args.no_binary else "FMU with a binary for this platform"
    return f"wrote {path} ({kind}, model {options.tag!r})"
