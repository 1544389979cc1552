"""Complete the modelDescription.xml that pythonfmu 0.7 writes, inside a built FMU.

pythonfmu writes no units, no ranges and an incomplete ModelStructure (no InitialUnknowns), which
``fmpy.validate_fmu`` flags on every pythonfmu FMU. :func:`complete_fmu` rewrites the FMU archive with:

- ``UnitDefinitions`` (every unit used, with its SI base-unit exponents) right after ``CoSimulation``,
- ``unit`` on every Real, ``min``/``max`` where the variable has a range,
- a complete ``ModelStructure``: every output in ``Outputs`` (no direct feedthrough: in co-simulation the
  outputs change only in doStep) and the expected ``InitialUnknowns`` with their dependencies on the
  parameters and inputs,
- optional capability flags (``canGetAndSetFMUstate``, ``canSerializeFMUstate``).

All other archive entries are copied unchanged; the archive is written deflated.
"""
from __future__ import annotations

import os
import re
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

__all__ = ["base_units", "complete_fmu", "complete_model_description"]

_BASE = {  # unit symbol: SI base exponents
    "kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3}, "Hz": {"s": -1},
}
_TOKEN = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def base_units(unit: str) -> dict[str, int]:
    """SI base exponents of a unit written like ``N.s/m2`` or ``m/s2`` (``1`` = dimensionless).

    Products are ``.``-separated, one ``/`` divides, a trailing integer is an exponent. Raises ValueError
    for a symbol it does not know.
    """
    if unit in ("", "1"):
        return {}
    num, _, den = unit.partition("/")
    out: dict[str, int] = {}
    for part, sign in ((num, 1), (den, -1)):
        if not part or part == "1":
            continue
        for token in part.split("."):
            m = _TOKEN.match(token)
            if not m or m.group(1) not in _BASE:
                raise ValueError(f"unit {unit!r}: unknown symbol {token!r}")
            power = int(m.group(2) or 1) * sign
            for base, e in _BASE[m.group(1)].items():
                out[base] = out.get(base, 0) + e * power
    return {k: v for k, v in out.items() if v}


def _fmt(x: float) -> str:
    return repr(float(x))


def complete_model_description(xml: bytes, specs: Mapping[str, object], flags: Mapping[str, bool] | None = None,
                               starts: Mapping[str, object] | None = None) -> bytes:
    """Return the completed modelDescription.xml.

    ``specs`` maps variable names to objects with ``unit``, ``min``, ``max`` and ``description``
    (:class:`elevator_sway.fmu.slave.VariableSpec`); every variable in the XML must have one. ``starts``: the
    variables' start values; a Real's start attribute is rewritten with all its digits (pythonfmu writes 16
    significant digits, which can move a value by one unit in the last place).
    """
    root = ET.fromstring(xml)
    cosim = root.find("CoSimulation")
    for key, value in (flags or {}).items():
        cosim.set(key, "true" if value else "false")
    svs = root.find("ModelVariables").findall("ScalarVariable")
    units: list[str] = []
    for sv in svs:
        name = sv.get("name")
        if name not in specs:
            raise ValueError(f"no specification for FMU variable {name!r}")
        spec = specs[name]
        if spec.description and not sv.get("description"):
            sv.set("description", spec.description)
        typ = sv[0]
        if typ.tag == "Real" and starts is not None and name in starts and typ.get("start") is not None:
            typ.set("start", _fmt(starts[name]))
        if typ.tag == "Real":
            unit = spec.unit or "1"
            base_units(unit)  # refuse unknown units at build time
            typ.set("unit", unit)
            if unit not in units:
                units.append(unit)
        if typ.tag in ("Real", "Integer"):
            if spec.min is not None:
                typ.set("min", _fmt(spec.min) if typ.tag == "Real" else str(int(spec.min)))
            if spec.max is not None:
                typ.set("max", _fmt(spec.max) if typ.tag == "Real" else str(int(spec.max)))
    # UnitDefinitions directly after CoSimulation (schema order)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    defs = ET.Element("UnitDefinitions")
    for unit in units:
        u = ET.SubElement(defs, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in base_units(unit).items()})
    root.insert(list(root).index(cosim) + 1, defs)
    # ModelStructure: outputs without feedthrough; the expected initial unknowns
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}
    ms = root.find("ModelStructure")
    for child in list(ms):
        ms.remove(child)
    known = " ".join(str(index[sv.get("name")]) for sv in svs if sv.get("causality") in ("parameter", "input"))
    outputs = [sv for sv in svs if sv.get("causality") == "output"]
    if outputs:
        el = ET.SubElement(ms, "Outputs")
        for sv in outputs:
            ET.SubElement(el, "Unknown", index=str(index[sv.get("name")]), dependencies="")
    initial = [sv for sv in svs
               if (sv.get("causality") == "output" and sv.get("initial", "calculated") in ("approx", "calculated"))
               or sv.get("causality") == "calculatedParameter"]
    if initial:
        el = ET.SubElement(ms, "InitialUnknowns")
        for sv in initial:
            ET.SubElement(el, "Unknown", index=str(index[sv.get("name")]), dependencies=known)
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def complete_fmu(path: str | os.PathLike, specs: Mapping[str, object], flags: Mapping[str, bool] | None = None,
                 replace: Mapping[str, bytes] | None = None, starts: Mapping[str, object] | None = None) -> Path:
    """Rewrite the FMU at ``path`` with a completed modelDescription.xml (and entries in ``replace``; ``starts``
    as in :func:`complete_model_description`)."""
    path = Path(path)
    replace = dict(replace or {})
    with zipfile.ZipFile(path) as zin:
        entries = [(info, zin.read(info.filename)) for info in zin.infolist()]
    fd, tmp = tempfile.mkstemp(suffix=".fmu", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zout:
            for info, data in entries:
                name = info.filename.replace("\\", "/")
                if name == "modelDescription.xml":
                    data = complete_model_description(data, specs, flags, starts)
                data = replace.pop(name, data)
                zout.writestr(name, data)
            for name, data in replace.items():
                zout.writestr(name, data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
