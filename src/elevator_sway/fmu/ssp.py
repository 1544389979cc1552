"""The SSP 1.0 packages: the three FMUs and their connections, one named experiment per package.

An SSP means one thing in every reading (:data:`SSP_RULE`). Tools read several ParameterBindings on a component
differently (Ecos applies the set named by ``--parameterSet`` and none without it; libcosim applies each
component's first binding; others apply all in order, or ignore them), so every SSP written here holds one
experiment: one binding per component, the set named after the experiment, and FMUs whose start values are that
experiment's (:func:`with_start_values`). ``build/ssp/ElevatorInBuilding.ssp`` is the default experiment,
stationary-bottom (the FMUs' own start values); ``build/ssp/<experiment>.ssp`` is each named experiment
(:func:`write_ssps`).

:func:`experiment_parameters` gives the FMU parameter values of a named experiment (also used by the fmpy
master); :func:`read_parameter_set` reads an .ssv file safely (no entity expansion, no external references;
malformed content is refused with the line and the element named); :func:`check_parameter_set` and
:func:`check_library_version` are the checks every runner makes before it runs an SSP. Element prefixes are
spelled ssd:/ssc:/ssv: literally, as Ecos's reader expects.
"""
from __future__ import annotations

import hashlib
import io
import math
import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..experiments import ParkedDrive, experiment, experiment_names
from ..parameters import Parameters
from ..profile import Profile

__all__ = ["CONNECTIONS", "DEFAULT_EXPERIMENT", "GROUND_RECORD", "ground_record_csv", "MAIN_SSP", "SSP_RULE",
           "experiment_parameters", "write_ssp",
           "write_operated_ssp", "OPERATED_SSP", "OPERATED_COMPONENTS", "OPERATED_CONNECTIONS",
           "write_ssps", "with_start_values", "read_parameter_set", "parameter_set_names", "check_parameter_set",
           "check_library_version", "installed_library_fingerprint", "fmu_library_fingerprint", "SSPError"]

DEFAULT_EXPERIMENT = "stationary-bottom"
"""The default experiment: the FMUs' start values, and the one experiment of ``ElevatorInBuilding.ssp``."""
MAIN_SSP = "ElevatorInBuilding.ssp"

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

OPERATED_SSP = "ElevatorInBuildingOperated.ssp"
"""The four FMUs: the default SSP's three and SwayOperation, which reads the roof motion and the drive's next
stop and commands the drive (:func:`write_operated_ssp`)."""
OPERATED_COMPONENTS = {**COMPONENTS, "operation": "SwayOperation"}
OPERATED_CONNECTIONS = CONNECTIONS + [
    ("building", "y_roof", "operation", "y_roof", "m"),
    ("building", "a_roof", "operation", "a_roof", "m/s2"),
    ("drive", "l_stop", "operation", "l_stop", "m"),
    ("drive", "l_brake", "operation", "l_brake", "m"),
    ("operation", "command.l", "drive", "command.l", "m"),
]
OPERATED_EXPERIMENT = {"trip_level": 0.05, "hold_time": 2.0, "reset_level": 0.02, "reset_time": 30.0}
"""The operation's values in the operated SSP: the default experiment's 0.1 m sine trips it after 2 s."""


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
    from ..experiments import QUAKE_OPERATION, is_operated, is_quake
    from ..operation import SENSOR_CODES

    quake = is_quake(name)
    sc = _run_experiment(name, params, **settings)
    default = Parameters()
    elevator = {k: v for k, v in params.as_dict().items() if v != getattr(default, k)}
    drive = sc.drive
    elevator["drive.l"] = float(drive.l_start)
    if quake:
        user_file = settings.get("ground_csv") or ""
        building = {"excitation": 2, "T1": params.T1, "zeta": params.zeta_building,
                    "participation": params.participation, "modal_mass": params.modal_mass,
                    "ground.file": str(Path(user_file).resolve()) if user_file else GROUND_RECORD,
                    "ground.baseline": bool(user_file)}
    else:
        building = {"excitation": 1, "T1": sc.sway.period, "A_roof": sc.sway.amplitude, "t_start": sc.sway.t_start}
    if isinstance(drive, ParkedDrive):
        motion = {"parked": True, "l_start": drive.l_start}
    elif isinstance(drive, Profile):
        motion = {"parked": False, "l_start": drive.l_start, "l_total": drive.l_total, "t_total": drive.t_total,
                  "v_max": drive.v_max, "a_max": drive.a_max, "direction": 1 if drive.direction == "up" else -1,
                  "t_start": drive.t_start}
    else:  # pragma: no cover - the named experiments use these two
        raise ValueError(f"experiment {name}: drive {drive!r} has no FMU equivalent")
    values = {"elevator": elevator, "building": building, "drive": motion}
    if is_operated(name):
        op = dict(QUAKE_OPERATION)
        values["operation"] = {"T1": params.T1, "sensor": SENSOR_CODES[op.pop("sensor")], **op}
    return values


def _run_experiment(name: str, params: Parameters | None, **settings):
    """The experiment ``name`` as :func:`elevator_sway.experiments.experiment` gives it; an operated one's is its
    plain experiment's (the run before the operation changes it)."""
    from ..experiments import is_operated

    return experiment(name.removesuffix("-operated") if is_operated(name) else name, params, **settings)


GROUND_RECORD = "ground.csv"
"""The file name of the ground record a quake experiment's BuildingSway copy ships in its resources (its
``ground.file``)."""


def ground_record_csv(name: str, params: Parameters | None = None, **settings) -> bytes | None:
    """The ground record of a quake experiment whose BuildingSway reads :data:`GROUND_RECORD` (the seeded synthetic
    motion, :func:`elevator_sway.experiments.quake_ground_motion`) as CSV bytes, time [s] and acceleration [m/s2]
    with every digit (it reads back bit for bit); None for an experiment without one, or one whose record is the
    user's file (``ground_csv``, which BuildingSway reads itself)."""
    from ..experiments import is_quake

    if not is_quake(name) or settings.get("ground_csv"):
        return None
    sway = _run_experiment(name, params, **settings).sway
    lines = ["# the ground acceleration record of experiment " + name, "time,acceleration"]
    lines += [f"{t!r},{a!r}" for t, a in zip(sway.t.tolist(), sway.ground_a.tolist())]
    return ("\n".join(lines) + "\n").encode()


def _value_element(parent: ET.Element, value) -> None:
    if isinstance(value, str):
        ET.SubElement(parent, f"{{{NS['ssv']}}}String", value=value)
    elif isinstance(value, bool):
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


SSP_RULE = ("One experiment per SSP, one ParameterBinding per component, the set named after the experiment; the "
            "FMUs' start values are that experiment too, so a tool that applies every binding, only the first, the "
            "one named, or none runs the same experiment. ElevatorInBuilding.ssp is the default experiment, "
            "stationary-bottom; <experiment>.ssp beside it is that named experiment (Ecos: --parameterSet "
            "<experiment> or none).")
"""The rule every SSP of :func:`write_ssp` follows (written into the SSD's System description)."""


def _ssd(fmu_vars: dict[str, dict[str, str]], name: str, stop_time: float, components: dict[str, str] = COMPONENTS,
         connections: list = CONNECTIONS) -> bytes:
    ssd, ssc = NS["ssd"], NS["ssc"]
    root = ET.Element(f"{{{ssd}}}SystemStructureDescription", name="ElevatorInBuilding", version="1.0")
    system = ET.SubElement(root, f"{{{ssd}}}System", name="ElevatorInBuilding",
                           description=f"elevator-sway: building sway and car drive into the rope-car-shoe-rail "
                           f"model; experiment {name}. {SSP_RULE}")
    elements = ET.SubElement(system, f"{{{ssd}}}Elements")
    for comp, model in components.items():
        c = ET.SubElement(elements, f"{{{ssd}}}Component", name=comp, source=f"resources/{model}.fmu",
                          type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(c, f"{{{ssd}}}Connectors")
        for var, (kind, unit) in fmu_vars[comp].items():
            cn = ET.SubElement(conns, f"{{{ssd}}}Connector", name=var, kind=kind)
            ET.SubElement(cn, f"{{{ssc}}}Real", unit=unit)
        bindings = ET.SubElement(c, f"{{{ssd}}}ParameterBindings")
        ET.SubElement(bindings, f"{{{ssd}}}ParameterBinding", source=f"ssv/{comp}/{name}.ssv")
    connections_list, connections = connections, ET.SubElement(system, f"{{{ssd}}}Connections")
    for a, out, b, inp, _ in connections_list:
        ET.SubElement(connections, f"{{{ssd}}}Connection", startElement=a, startConnector=out, endElement=b,
                      endConnector=inp)
    ET.SubElement(root, f"{{{ssd}}}DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def _start_text(kind: str, value) -> str:
    if kind == "String":
        return str(value)
    if kind == "Boolean":
        return "true" if value else "false"
    return str(int(value)) if kind == "Integer" else repr(float(value))


def _start_value(kind: str, text: str):
    if kind == "String":
        return text
    if kind == "Boolean":
        return text in ("true", "1")
    return int(text) if kind == "Integer" else float(text)


def with_start_values(fmu: Path, values: dict[str, float | int | bool | str], tag: str,
                      resources: dict[str, bytes] | None = None) -> bytes:
    """The FMU at ``fmu`` as bytes, with the start values ``values`` where they differ from its own.

    Unchanged if none differ and ``resources`` is empty. Otherwise the copy carries them in
    ``resources/start_values.json`` (read by the FMU when it is instantiated,
    :data:`elevator_sway.fmu.slave.START_VALUES`) and in its modelDescription.xml, with a GUID of its own (uuid5 of
    the original GUID and ``tag``), and the files ``resources`` ({name in the resources folder: bytes}, such as a
    ground record).
    """
    import json
    import uuid

    with zipfile.ZipFile(fmu) as z:
        entries = [(info.filename, z.read(info.filename)) for info in z.infolist()]
    md = dict(entries)["modelDescription.xml"]
    root = ET.fromstring(md)
    changed = {}
    for sv in root.iter("ScalarVariable"):
        name = sv.get("name")
        if name in values:
            typ = sv[0]
            text = _start_text(typ.tag, values[name])
            if typ.get("start") is None or _start_value(typ.tag, typ.get("start")) != _start_value(typ.tag, text):
                typ.set("start", text)
                changed[name] = values[name]
    unknown = set(values) - {sv.get("name") for sv in root.iter("ScalarVariable")}
    if unknown:
        raise ValueError(f"{fmu.name} has no variable(s) {sorted(unknown)}")
    if not changed and not resources:
        return fmu.read_bytes()
    root.set("guid", "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"{root.get('guid')}/{tag}")) + "}")
    ET.indent(root, space="  ")
    entries = [(n, b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
                if n == "modelDescription.xml" else d) for n, d in entries]
    entries.append(("resources/start_values.json", json.dumps(changed, indent=1, sort_keys=True).encode()))
    entries += [(f"resources/{n}", d) for n, d in (resources or {}).items()]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for n, d in entries:
            z.writestr(n, d)
    return buf.getvalue()


def _write_ssp(path: str | os.PathLike, fmus: dict[str, Path], experiment_name: str, set_name: str,
               values: dict[str, dict], components: dict[str, str], connections,
               resources: dict[str, dict[str, bytes]] | None = None) -> Path:
    """Write an SSP of ``components`` (component -> FMU model) wired by ``connections``: the SSD, each FMU with
    the start values ``values[component]`` (and the files ``resources[component]`` in its resources folder) and
    its parameter set ``ssv/<component>/<set_name>.ssv``. The file appears whole or not at all. Returns the
    path."""
    from fmpy import read_model_description

    path = Path(path)
    fmu_vars: dict[str, dict[str, tuple[str, str]]] = {}
    for comp, model in components.items():
        md = read_model_description(str(fmus[model]))
        fmu_vars[comp] = {v.name: (v.causality, v.unit or "1") for v in md.modelVariables
                          if v.causality in ("input", "output") and v.type == "Real"}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".ssp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", _ssd(fmu_vars, set_name, experiment(experiment_name).duration,
                                                   components, connections))
            for comp, model in components.items():
                # an FMU is a deflated archive already: stored as it is
                fmu = with_start_values(Path(fmus[model]), values[comp], set_name, (resources or {}).get(comp))
                z.writestr(f"resources/{model}.fmu", fmu, compress_type=zipfile.ZIP_STORED)
                z.writestr(f"ssv/{comp}/{set_name}.ssv", _parameter_set(set_name, values[comp]))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_ssp(path: str | os.PathLike, fmus: dict[str, Path], experiment_name: str = DEFAULT_EXPERIMENT) -> Path:
    """Write the SSP of one named experiment to ``path`` from the built FMUs {model name: path}; returns the path.

    One ParameterBinding per component (``ssv/<component>/<experiment>.ssv``, the set named after the
    experiment), and FMUs whose start values are the experiment's (:func:`with_start_values`): see
    :data:`SSP_RULE`. A quake experiment's BuildingSway copy ships its ground record (:func:`ground_record_csv`)
    in its resources as :data:`GROUND_RECORD`, its ``ground.file``; an operated one has the four FMUs
    (:data:`OPERATED_COMPONENTS`, :data:`OPERATED_CONNECTIONS`). Raises ValueError for an experiment the FMUs
    cannot run.
    """
    values = experiment_parameters(experiment_name)
    record = ground_record_csv(experiment_name)
    operated = "operation" in values
    return _write_ssp(path, fmus, experiment_name, experiment_name, values,
                      OPERATED_COMPONENTS if operated else COMPONENTS, OPERATED_CONNECTIONS if operated else CONNECTIONS,
                      None if record is None else {"building": {GROUND_RECORD: record}})


def write_operated_ssp(path: str | os.PathLike, fmus: dict[str, Path], experiment_name: str = DEFAULT_EXPERIMENT,
                       operation: dict | None = None) -> Path:
    """Write the SSP of the four FMUs (:data:`OPERATED_COMPONENTS`, :data:`OPERATED_CONNECTIONS`): the named
    experiment ``experiment_name`` with SwayOperation connected (its values ``operation``, default
    :data:`OPERATED_EXPERIMENT`); one parameter set, ``<experiment>-operated``, as :data:`SSP_RULE` asks.
    Returns the path."""
    values = experiment_parameters(experiment_name)
    values["operation"] = dict(OPERATED_EXPERIMENT if operation is None else operation)
    return _write_ssp(path, fmus, experiment_name, f"{experiment_name}-operated", values, OPERATED_COMPONENTS,
                      OPERATED_CONNECTIONS)


def write_ssps(folder: str | os.PathLike, fmus: dict[str, Path]) -> list[Path]:
    """Write ``ElevatorInBuilding.ssp`` (the default experiment) and ``<experiment>.ssp`` for every named
    experiment the FMUs can run into ``folder``; returns the paths, the main SSP first."""
    folder = Path(folder)
    paths = [write_ssp(folder / MAIN_SSP, fmus, DEFAULT_EXPERIMENT)]
    for name in experiment_names():
        paths.append(write_ssp(folder / f"{name}.ssp", fmus, name))
    return paths


def parameter_set_names(ssp: str | os.PathLike) -> list[str]:
    """The names of the parameter sets an SSP's components are bound to (in order, each once)."""
    names: list[str] = []
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        for binding in root.iter(f"{{{NS['ssd']}}}ParameterBinding"):
            source = binding.get("source")
            if source and source in z.namelist():
                name, _ = read_parameter_set(z.read(source), source)
                if name not in names:
                    names.append(name)
    return names


def check_parameter_set(ssp: str | os.PathLike, name: str | None) -> str:
    """The parameter set ``name`` of the SSP (None: its only one); raises SSPError listing the known names when
    the SSP has no set of that name, and naming the SSP of that experiment if it is one."""
    known = parameter_set_names(ssp)
    if name is None:
        if len(known) != 1:
            raise SSPError(f"{ssp}: name one of its parameter sets: {', '.join(known) or 'none'}")
        return known[0]
    if name not in known:
        hint = (f"; the SSP of experiment {name!r} is {Path(ssp).with_name(name + '.ssp')}"
                if name in experiment_names() else f"; the named experiments are: {', '.join(experiment_names())}")
        raise SSPError(f"{ssp} has no parameter set {name!r} (known: {', '.join(known) or 'none'}){hint}")
    return name


def library_fingerprint(files: dict[str, bytes]) -> str:
    """The content hash of an elevator_sway package from {path relative to the package: bytes} (its .py files):
    the hash the FMU boot compares (``fmu_src/elevator_sway_fmu_boot.py``)."""
    digest = hashlib.sha256()
    for rel in sorted(f for f in files if f.endswith(".py")):
        digest.update(rel.encode())
        digest.update(files[rel])
    return digest.hexdigest()[:16]


def installed_library_fingerprint() -> str:
    """:func:`library_fingerprint` of the elevator_sway package this process imports."""
    package = Path(__file__).resolve().parents[1]
    return library_fingerprint({f.relative_to(package).as_posix(): f.read_bytes() for f in package.rglob("*.py")})


def fmu_library_fingerprint(fmu: bytes | str | os.PathLike) -> str:
    """:func:`library_fingerprint` of the elevator_sway package shipped in an FMU (a path or the archive bytes)."""
    prefix = "resources/elevator_sway/"
    with zipfile.ZipFile(io.BytesIO(fmu) if isinstance(fmu, bytes) else fmu) as z:
        return library_fingerprint({n[len(prefix):]: z.read(n) for n in z.namelist()
                                    if n.startswith(prefix) and "__pycache__" not in n})


def check_library_version(ssp: str | os.PathLike) -> None:
    """Raise SSPError if an FMU in the SSP ships another elevator_sway than the one installed (names the FMU,
    both fingerprints and the cure)."""
    here = installed_library_fingerprint()
    with zipfile.ZipFile(ssp) as z:
        for n in z.namelist():
            if n.startswith("resources/") and n.endswith(".fmu"):
                have = fmu_library_fingerprint(z.read(n))
                if have != here:
                    raise SSPError(f"{ssp}: {n} was built from another elevator_sway version ({have}; this one is "
                                   f"{here}): rebuild the FMUs and SSPs with 'python build_fmu.py'")


_MAX_SSV_BYTES = 1 << 20


def read_parameter_set(data: bytes, source: str = "<ssv>") -> tuple[str, dict[str, float | int | bool]]:
    """Parse an .ssv parameter set; returns (set name, {parameter: value}).

    Only ssv:Real, ssv:Integer, ssv:Boolean and ssv:String values are accepted. Refuses (SSPError, naming ``source``, the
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
            elif kind == "String":
                value = text
            else:
                raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r}: ssv:{kind} is not supported "
                               "(Real, Integer, Boolean, String)")
        except ValueError as e:
            raise SSPError(f"{source}: line {line_of(name)}: parameter {name!r}: value {text!r} is invalid "
                           f"for ssv:{kind} ({e})") from None
        values[name] = value
    return set_name, values
