"""The SSP 1.0 package ``ElevatorInBuilding.ssp``: the three FMUs, their connections, a parameter set per experiment.

:func:`write_ssp` writes ``SystemStructure.ssd`` (components, connectors, connections), ``resources/*.fmu``
and one ``ssv/<experiment>.ssv`` per named experiment, bound to every component, so that a master such as
Ecos runs an experiment with ``--parameterSet <experiment>``. :func:`experiment_parameters` gives the FMU
parameter values of a named experiment (also used by the fmpy master), :func:`read_parameter_set` reads an
.ssv file safely (no entity expansion, no external references; malformed content is refused with the line
and the element named). Element prefixes are spelled ssd:/ssc:/ssv: literally, as Ecos's reader expects.
"""
from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..experiments import ParkedDrive, experiment, experiment_names
from ..parameters import Parameters
from ..profile import Profile

__all__ = ["CONNECTIONS", "experiment_parameters", "write_ssp", "read_parameter_set", "SSPError"]

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

COMPONENTS = {"building": "BuildingSway", "drive": "ElevatorDrive", "elevator": "ElevatorRopeCarRail"}
"""Component name in the system: FMU model name."""

CONNECTIONS = [  # (from component, output, to component, input, unit)
    ("building", "y_roof", "elevator", "building.y_roof", "m"),
    ("building", "v_roof", "elevator", "building.v_roof", "m/s"),
    ("drive", "l", "elevator", "drive.l", "m"),
    ("drive", "v", "elevator", "drive.v", "m/s"),
    ("drive", "a", "elevator", "drive.a", "m/s2"),
]


class SSPError(ValueError):
    """A malformed SSP parameter set (names the file, line and element)."""


def experiment_parameters(name: str, params: Parameters | None = None,
                          **settings) -> dict[str, dict[str, float | int | bool]]:
    """FMU parameter values of a named experiment: {component: {variable: value}} (SI units).

    The elevator's parameters differing from the defaults, the building's sine, the drive's run (or a parked
    car), and the elevator's ``drive.l`` start so that it starts where the drive does. ``settings``: scenario
    settings of the experiment (``landing``, ``v_max``, ...).
    """
    params = params or Parameters()
    sc = experiment(name, params, **settings)
    default = Parameters()
    elevator = {k: v for k, v in params.as_dict().items() if v != getattr(default, k)}
    drive = sc.drive
    elevator["drive.l"] = float(drive.l_start)
    building = {"excitation": 1, "T1": sc.sway.period, "A_roof": sc.sway.amplitude, "t_start": sc.sway.t_start}
    if isinstance(drive, ParkedDrive):
        motion = {"parked": True, "l_start": drive.l_start}
    elif isinstance(drive, Profile):
        motion = {"parked": False, "l_start": drive.l_start, "l_total": drive.l_total, "t_total": drive.t_total,
                  "v_max": drive.v_max, "a_max": drive.a_max, "direction": 1 if drive.direction == "up" else -1,
                  "t_start": drive.t_start}
    else:  # pragma: no cover - the named experiments use these two
        raise ValueError(f"experiment {name}: drive {drive!r} has no FMU equivalent")
    return {"elevator": elevator, "building": building, "drive": motion}


def _value_element(parent: ET.Element, value) -> None:
    if isinstance(value, bool):
        ET.SubElement(parent, f"{{{NS['ssv']}}}Boolean", value="true" if value else "false")
    elif isinstance(value, int):
        ET.SubElement(parent, f"{{{NS['ssv']}}}Integer", value=str(value))
    else:
        ET.SubElement(parent, f"{{{NS['ssv']}}}Real", value=repr(float(value)))


def _parameter_set(name: str, values: dict) -> bytes:
    root = ET.Element(f"{{{NS['ssv']}}}ParameterSet", version="1.0", name=name)
    plist = ET.SubElement(root, f"{{{NS['ssv']}}}Parameters")
    for var, value in values.items():
        p = ET.SubElement(plist, f"{{{NS['ssv']}}}Parameter", name=var)
        _value_element(p, value)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def _ssd(fmu_vars: dict[str, dict[str, str]], sets: list[str], stop_time: float) -> bytes:
    ssd, ssc = NS["ssd"], NS["ssc"]
    root = ET.Element(f"{{{ssd}}}SystemStructureDescription", name="ElevatorInBuilding", version="1.0")
    system = ET.SubElement(root, f"{{{ssd}}}System", name="ElevatorInBuilding",
                           description="elevator-sway: building sway and car drive into the rope-car-shoe-rail model. "
                           "Each component's ParameterBindings are alternatives, one per named experiment: select one "
                           f"by its name (Ecos: --parameterSet NAME). A tool that applies all of them in order ends "
                           f"with the last, {sets[-1]}, the default experiment.")
    elements = ET.SubElement(system, f"{{{ssd}}}Elements")
    for comp, model in COMPONENTS.items():
        c = ET.SubElement(elements, f"{{{ssd}}}Component", name=comp, source=f"resources/{model}.fmu",
                          type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(c, f"{{{ssd}}}Connectors")
        for var, (kind, unit) in fmu_vars[comp].items():
            cn = ET.SubElement(conns, f"{{{ssd}}}Connector", name=var, kind=kind)
            ET.SubElement(cn, f"{{{ssc}}}Real", unit=unit)
        bindings = ET.SubElement(c, f"{{{ssd}}}ParameterBindings")
        for s in sets:
            ET.SubElement(bindings, f"{{{ssd}}}ParameterBinding", source=f"ssv/{comp}/{s}.ssv")
    connections = ET.SubElement(system, f"{{{ssd}}}Connections")
    for a, out, b, inp, _ in CONNECTIONS:
        ET.SubElement(connections, f"{{{ssd}}}Connection", startElement=a, startConnector=out, endElement=b,
                      endConnector=inp)
    ET.SubElement(root, f"{{{ssd}}}DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def write_ssp(path: str | os.PathLike, fmus: dict[str, Path], experiments: list[str] | None = None) -> Path:
    """Write the SSP archive to ``path`` from the built FMUs {model name: path}; returns the path.

    ``experiments``: the parameter sets to include (default: every named experiment that the FMUs can run).
    """
    from fmpy import read_model_description

    path = Path(path)
    names = experiments or experiment_names()
    sets = {}
    for name in names:
        try:
            sets[name] = experiment_parameters(name)
        except ValueError:
            continue
    fmu_vars: dict[str, dict[str, tuple[str, str]]] = {}
    for comp, model in COMPONENTS.items():
        md = read_model_description(str(fmus[model]))
        fmu_vars[comp] = {v.name: (v.causality, v.unit or "1") for v in md.modelVariables
                          if v.causality in ("input", "output") and v.type == "Real"}
    stop = max(experiment(n).duration for n in sets)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".ssp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            # the default experiment (the first name) last: a tool that applies every binding runs it
            order = list(sets)[1:] + list(sets)[:1]
            z.writestr("SystemStructure.ssd", _ssd(fmu_vars, order, stop))
            for model, fmu in fmus.items():
                z.write(fmu, f"resources/{model}.fmu")
            for name, comps in sets.items():
                for comp, values in comps.items():
                    z.writestr(f"ssv/{comp}/{name}.ssv", _parameter_set(name, values))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


_MAX_SSV_BYTES = 1 << 20


def read_parameter_set(data: bytes, source: str = "<ssv>") -> tuple[str, dict[str, float | int | bool]]:
    """Parse an .ssv parameter set; returns (set name, {parameter: value}).

    Only ssv:Real, ssv:Integer and ssv:Boolean values are accepted. Refuses (SSPError, naming ``source``, the
    line and the element) a DOCTYPE or entity declaration, a file over 1 MiB, a missing name or value, a
    non-finite or non-numeric value, and duplicate parameters.
    """
    if len(data) > _MAX_SSV_BYTES:
        raise SSPError(f"{source}: {len(data)} bytes is larger than the {_MAX_SSV_BYTES} allowed for a parameter set")
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise SSPError(f"{source}: DOCTYPE/ENTITY declarations are not allowed in a parameter set")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        raise SSPError(f"{source}: line {e.position[0]}, column {e.position[1]}: malformed XML ({e})") from None
    ssv = NS["ssv"]
    if root.tag != f"{{{ssv}}}ParameterSet":
        raise SSPError(f"{source}: the root element is {root.tag!r}, expected ssv:ParameterSet")
    set_name = root.get("name")
    if not set_name:
        raise SSPError(f"{source}: ssv:ParameterSet has no name")
    plist = root.find(f"{{{ssv}}}Parameters")
    values: dict[str, float | int | bool] = {}
    lines = data.decode("utf-8", errors="replace").splitlines()

    def line_of(name: str) -> int:
        for i, text in enumerate(lines, 1):
            if f'name="{name}"' in text:
                return i
        return 0

    for p in (plist if plist is not None else []):
        name = p.get("name")
        if not name:
            raise SSPError(f"{source}: an ssv:Parameter without a name")
        if name in values:
            raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r} is given twice")
        if len(p) != 1:
            raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r} needs exactly one value element")
        v = p[0]
        kind = v.tag.split("}")[-1]
        text = v.get("value")
        if text is None:
            raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r}: ssv:{kind} has no value")
        try:
            if kind == "Real":
                value = float(text)
                if not math.isfinite(value):
                    raise ValueError("not finite")
            elif kind == "Integer":
                value = int(text)
            elif kind == "Boolean":
                if text not in ("true", "false", "1", "0"):
                    raise ValueError("not a Boolean")
                value = text in ("true", "1")
            else:
                raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r}: ssv:{kind} is not supported "
                               "(Real, Integer, Boolean)")
        except ValueError as e:
            raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r}: value {text!r} is invalid "
                           f"for ssv:{kind} ({e})") from None
        values[name] = value
    return set_name, values
