"""The servo model as an FMI 2.0 co-simulation FMU, with its C sources and a binary for this
platform.

:func:`fmu` writes ``<name>.fmu`` (a zip) laid out as the FMI project's reference FMUs are:

* ``modelDescription.xml``: input ``u`` (the valve command [V], held over a step), outputs the
  state (``y`` [m], ``v`` [m/s], ``Pa``, ``Pb`` [Pa] and the states a model option adds) and the
  friction ``mode`` (Integer: 0 stick, 1 band, 2 slip, 3 end stop) and ``events`` (switches
  located in the last step); every :class:`~workbench.ServoParams` field a parameter (fixed:
  set before the end of initialization) with its unit, range and source; the start state
  ``y0, v0, Pa0, Pb0, ...`` (default: the operating point of the exported parameters at the
  given position), the loop's sample time ``Ts`` [s] and substeps ``nsub``;
* ``sources/``: ``model.c`` and ``config.h`` (generated, :mod:`._fmucode`), the shared layer
  ``fmi2Functions.c``, ``model_io.c`` and ``model.h``, ``all.c`` (the three in one translation
  unit) and ``buildDescription.xml``; the FMI headers are the importer's;
* ``binaries/<platform>/<name>.<so|dylib|dll>``: compiled here (``-O2 -ffp-contract=off``).

``fmi2DoStep`` runs the workbench's own loop for the held command: for a step that is a
multiple of ``Ts`` each sample is RK4 with ``nsub`` substeps and the friction and end-stop
switches located inside it, exactly :func:`workbench.simulate`'s integrator (translated from its
Python, the right-hand side printed by sympy from the symbolic model); another step is one
integration of that length with enough substeps. A run therefore equals ``wb.simulate`` bit for
bit (the tests check it through FMPy). Parameters set through FMI are checked as
:class:`~workbench.ServoParams` checks them (a field's range when set, the relations between
fields when the initialization ends): a bad value gets ``fmi2Error`` with a logged message
naming the field.

The start state does not follow a changed parameter: set ``y0 ... Pb0`` to the rest state of
the new parameters (``wb.operating_point(p_new).x``) when a change moves it (supply pressure,
valve or leak parameters).

The archive is deterministic: the same inputs give the same bytes (fixed timestamps and order,
a token derived from the contents).
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .._version import __version__
from .._checks import integer, number, show
from ..options import ModelOptions
from ..params import ServoParams
from .controller import check_name, params_text
from ._fmucode import (VR_EVENTS, VR_MODE, VR_NSUB, VR_P, VR_TS, VR_U, VR_X, VR_X0, config_h,
                       model_c)

__all__ = ["fmu", "fmu_sources", "MODE_DESCRIPTION"]

_LAYER = Path(__file__).with_name("fmi2")
#: The shared layer's files, the same in every FMU.
_LAYER_FILES = ("fmi2Functions.c", "model_io.c", "model.h")
#: The friction-mode codes of the ``mode`` output.
MODE_DESCRIPTION = "friction mode: 0 stick, 1 band, 2 slip, 3 end stop"
_DATE = (1980, 1, 1, 0, 0, 0)


def _platform():
    try:
        import fmpy
    except ImportError:
        raise ImportError("writing an FMU needs FMPy (the FMI headers and the platform names): "
                          "pip install 'workbench[export]'") from None
    return fmpy.platform, fmpy.sharedLibraryExtension


def _range_text(md) -> str:
    parts = []
    if md["lo"] is not None:
        parts.append(f"{'>' if md['lo_open'] else '>='} {md['lo']:g}")
    if md["hi"] is not None:
        parts.append(f"{'<' if md['hi_open'] else '<='} {md['hi']:g}")
    return " and ".join(parts) if parts else "any finite value"


def _model_description(name, guid, params, options, x0, u0, Ts, nsub, state_names,
                       state_units, description) -> str:
    units = set()
    var, outputs = [], []

    def add(vr, vname, causality, variability, desc, typ="Real", start=None, unit=None,
            initial=None, lo=None, hi=None):
        attrs = [f"name={quoteattr(vname)}", f'valueReference="{vr}"',
                 f'causality="{causality}"', f'variability="{variability}"']
        if initial:
            attrs.append(f'initial="{initial}"')
        attrs.append(f"description={quoteattr(desc)}")
        inner = []
        if start is not None:
            inner.append(f'start="{start!r}"' if typ == "Real" else f'start="{int(start)}"')
        if unit:
            inner.append(f"unit={quoteattr(unit)}")
            units.add(unit)
        if lo is not None:
            inner.append(f'min="{lo!r}"')
        if hi is not None:
            inner.append(f'max="{hi!r}"')
        var.append(f"    <ScalarVariable {' '.join(attrs)}>\n      <{typ} {' '.join(inner)}/>"
                   f"\n    </ScalarVariable>")
        if causality == "output":
            outputs.append(len(var))

    add(VR_U, "u", "input", "discrete", "valve command (0-10 V, 5 V the centre; saturated by "
        "the valve), held over each step", start=float(u0), unit="V")
    for i, (n, un) in enumerate(zip(state_names, state_units)):
        add(VR_X + i, n, "output", "continuous", f"state {n}", unit=un, initial="calculated")
    add(VR_MODE, "mode", "output", "discrete", MODE_DESCRIPTION, typ="Integer",
        initial="calculated")
    add(VR_EVENTS, "events", "output", "discrete", "friction-mode and end-stop switches "
        "located in the last step", typ="Integer", initial="calculated")
    for i, f in enumerate(dataclasses.fields(ServoParams)):
        md = f.metadata
        add(VR_P + i, f.name, "parameter", "fixed",
            f"{md['source']} (range: {_range_text(md)})", start=getattr(params, f.name),
            unit=md["unit"], initial="exact", lo=md["lo"], hi=md["hi"])
    for i, (n, un) in enumerate(zip(state_names, state_units)):
        add(VR_X0 + i, f"{n}0", "parameter", "fixed", f"start value of {n}", start=float(x0[i]),
            unit=un, initial="exact")
    add(VR_TS, "Ts", "parameter", "fixed", "sample time of the workbench's loop: a step that "
        "is a multiple of it runs whole samples", start=float(Ts), unit="s", initial="exact",
        lo=0.0)
    add(VR_NSUB, "nsub", "parameter", "fixed", "RK4 substeps per sample", typ="Integer",
        start=nsub, initial="exact", lo=None)
    unit_defs = "\n".join(f"    <Unit name={quoteattr(u)}/>" for u in sorted(units))
    unknowns = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName={quoteattr(name)}
  guid="{guid}"
  description={quoteattr(description)}
  generationTool="workbench {__version__}"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier={quoteattr(name)}
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="all.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
{unit_defs}
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="errors: bad parameters, a failed step"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="40" stepSize={quoteattr(repr(float(Ts)))}/>

  <ModelVariables>
{chr(10).join(var)}
  </ModelVariables>

  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
"""


_BUILD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier={name}>
    <SourceFileSet language="C99">
      <SourceFile name="fmi2Functions.c"/>
      <SourceFile name="model_io.c"/>
      <SourceFile name="model.c"/>
    </SourceFileSet>
  </BuildConfiguration>
</fmiBuildDescription>
"""
_ALL = ('/* every source of the FMU in one translation unit */\n#include "fmi2Functions.c"\n'
        '#include "model_io.c"\n#include "model.c"\n')


def _check_name(name) -> str:
    return check_name(name)


def fmu_sources(params=None, model=None, *, name: str = "servo", y0: float = 0.0,
                Ts: float = 1e-3, nsub: int | None = None) -> dict:
    """The text files of the FMU (``modelDescription.xml`` and ``sources/...``) as
    {archive path: bytes}; parameters as :func:`fmu`."""
    from ..model.operating import operating_point
    from ..model.plant import Plant
    from ..model.variants import module
    from ._plant import plant_program
    params = ServoParams.coerce(params)
    options = ModelOptions.coerce(model)
    name = _check_name(name)
    Ts = number("Ts", Ts, "s", positive=True)
    y0 = number("y0", y0, "m")
    plant = Plant(params, options)              # the parameter checks of the options
    nsub = None if nsub is None else integer("nsub", nsub, minimum=1)
    op = operating_point(params, y0, "forward", options)
    mod = module(options)
    try:
        prog = plant_program(mod)
    except TypeError as exc:        # UnsupportedError, or a law the C printer cannot print
        raise type(exc)(f"the model {options.tag!r} ({options.as_dict()}) cannot be exported: "
                        f"{exc}") from None
    nsub = plant.default_nsub(Ts) if nsub is None else nsub
    description = (f"Pneumatic rodless-cylinder position servo (Festo MPYE valve, SMC CY3R25-200), "
                   f"model {options.tag!r}, the workbench's loop inside fmi2DoStep")
    md0 = _model_description(name, "{GUID}", params, options, op.x, op.u, Ts, nsub,
                             plant.state_names, plant.state_units, description)
    header = "\n".join([
        f"/* {name}: model.c of the FMU written by workbench {__version__} "
        "(workbench.export.fmu). Generated: do not edit.",
        f" * model options: {options.as_dict()}",
        f" * parameters: {params_text(params)}", " */"])
    body = model_c(header, prog, params, options, op.x, op.u, Ts, nsub, plant.state_names,
                   plant.state_units)
    layer = {f: (_LAYER / f).read_text(encoding="utf-8") for f in _LAYER_FILES}
    h = hashlib.sha256()
    for part in (md0, body, *layer.values()):
        h.update(part.encode())
    guid = "{" + str(uuid.UUID(bytes=h.digest()[:16], version=4)) + "}"
    files = {"modelDescription.xml": md0.replace("{GUID}", guid),
             "sources/config.h": config_h(name, guid, mod.NX, len(params.vector()),
                                          mod.I_stroke),
             "sources/model.c": body,
             **{f"sources/{f}": layer[f] for f in _LAYER_FILES},
             "sources/all.c": _ALL,
             "sources/buildDescription.xml": _BUILD.format(name=quoteattr(name))}
    return {k: v.encode("utf-8") for k, v in files.items()}


def _zip(files: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for path in sorted(files):
            info = zipfile.ZipInfo(path, date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if path.startswith("binaries/") else 0o644) << 16
            info.create_system = 3
            zf.writestr(info, files[path], compresslevel=9)
    return buf.getvalue()


def _build(files: dict, name: str, ext: str) -> bytes:
    """The shared library of the FMU's sources, compiled in a fresh folder on relative paths
    (so that no path enters the binary)."""
    from ._compile import CFLAGS, compile_shared, fmi_include_dir
    tmp = Path(tempfile.mkdtemp(prefix="wbfmu-"))
    try:
        src = tmp / "sources"
        src.mkdir()
        for path, data in files.items():
            if path.startswith("sources/"):
                (tmp / path).write_bytes(data)
        out = src / f"{name}{ext}"
        compile_shared([src / "all.c"], out, include=[".", str(fmi_include_dir())],
                       flags=CFLAGS + ("-fvisibility=hidden",))
        return out.read_bytes()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def fmu(params=None, model=None, path="servo.fmu", *, name: str | None = None,
        y0: float = 0.0, Ts: float = 1e-3, nsub: int | None = None,
        binary: bool = True) -> Path:
    """Write the servo model as an FMI 2.0 co-simulation FMU (module notes).

    Parameters
    ----------
    params : ServoParams, optional
        The parameters (the FMU's start values). Default: the consistent preset.
    model : ModelOptions or dict, optional
        The model options (:class:`workbench.ModelOptions`). Default: the paper's model.
    path : str or Path
        The ``.fmu`` file to write (atomically). Default ``servo.fmu``.
    name : str, optional
        The model identifier (a C identifier; the binary's name). Default: the file's stem
        if it is one, else ``"servo"``.
    y0 : float
        Start position [m] of the default start state (the operating point there).
    Ts : float
        Sample time [s] of the loop inside ``fmi2DoStep``. Default 1e-3.
    nsub : int, optional
        RK4 substeps per sample. Default: those :func:`workbench.simulate` uses for these
        parameters and this Ts (its accuracy budget, :meth:`workbench.Plant.default_nsub`);
        they stay fixed when parameters are changed through FMI.
    binary : bool
        Compile the binary for this platform (needs a C compiler). Default True; False
        writes a source-only FMU.

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    ImportError
        FMPy is missing (``pip install 'workbench[export]'``).
    workbench.export.NoCompilerError
        ``binary=True`` and no C compiler.

    Examples
    --------
    >>> import tempfile, os, workbench as wb
    >>> out = wb.export.fmu(path=os.path.join(tempfile.mkdtemp(), "servo.fmu"))  # doctest: +SKIP
    """
    path = Path(path)
    if path.suffix != ".fmu":
        raise ValueError(f"path must end in .fmu, got {show(str(path))}")
    if name is None:
        stem = path.stem
        try:
            name = _check_name(stem)
        except ValueError:
            name = "servo"
    files = fmu_sources(params, model, name=name, y0=y0, Ts=Ts, nsub=nsub)
    if binary:
        plat, ext = _platform()
        files[f"binaries/{plat}/{name}{ext}"] = _build(files, name, ext)
    from .._io import atomic_write_bytes
    atomic_write_bytes(path, _zip(files))
    return path
