"""Build the four FMUs and the SSPs: ``python build_fmu.py [--out build]`` (``--native``: the native FMUs).

1. pythonfmu builds each adapter in ``fmu_src/`` (ElevatorRopeCarRail, BuildingSway, ElevatorDrive,
   SwayOperation) with the library ``src/elevator_sway`` and ``fmu_src/requirements.txt`` in its resources.
2. modelDescription.xml is completed (units, ranges, ModelStructure, state flags):
   :mod:`elevator_sway.fmu.model_description`.
3. A C shim goes in front of the Linux binary (libpython for C/C++ hosts, fmi2Error on failure):
   :mod:`elevator_sway.fmu.shim`.
4. The SSPs, one experiment each (:mod:`elevator_sway.fmu.ssp`): ``build/ssp/ElevatorInBuilding.ssp`` is the
   default experiment, stationary-bottom, and ``build/ssp/<experiment>.ssp`` each named experiment, each
   connecting ElevatorRopeCarRail, BuildingSway and ElevatorDrive; ``ElevatorInBuildingOperated.ssp`` connects
   all four (SwayOperation too).

Writes ``build/fmu/<Name>.fmu`` and ``build/ssp/*.ssp``; prints what it built.

``python build_fmu.py --native [--set NAME=VALUE ...]`` builds the native FMUs instead (no Python needed to run
them; the model's setup frozen for the defaults or the parameters set): ``build/fmu-native/<Name>.fmu``
with a linux64 binary, and a win64 one when the mingw-w64 cross compiler ``x86_64-w64-mingw32-gcc`` is
installed (:mod:`elevator_sway.fmu.native`, docs/native-fmu.md).
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
FMU_SRC = ROOT / "fmu_src"
FMUS = ("ElevatorRopeCarRail", "BuildingSway", "ElevatorDrive", "SwayOperation")


def _slave_class(name: str):
    """Import fmu_src/<name>.py and return its slave class (the one named like the file)."""
    sys.path.insert(0, str(FMU_SRC))
    spec = importlib.util.spec_from_file_location(name, FMU_SRC / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return getattr(module, name)


def documentation(name: str, cls, slave, folder: Path) -> Path:
    """Write documentation/index.html of one FMU: what it models (its module docstring) and every variable."""
    import ast
    import html

    doc = ast.get_docstring(ast.parse((FMU_SRC / f"{name}.py").read_text())) or ""
    rows = "".join(
        f"<tr><td><code>{html.escape(n)}</code></td><td>{s.causality}"
        f"{(' (tunable)' if s.tunable else ' (fixed)') if s.causality == 'parameter' else ''}</td>"
        f"<td>{html.escape(s.unit)}</td>"
        f"<td>{html.escape(s.range_text()) if s.kind is not bool else ''}</td><td>{html.escape(s.description)}</td></tr>"
        for n, s in slave.specs.items())
    text = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{name}</title></head><body>"
            f"<h1>{name}</h1><p>{html.escape(cls.description)}</p><pre>{html.escape(doc)}</pre>"
            "<p>Equations: docs/model.md of the elevator-sway project (the MODEL.md sections named above); the library "
            "<code>elevator_sway</code> ships in <code>resources/</code>.</p>"
            "<table border='1' cellspacing='0' cellpadding='3'><tr><th>variable</th><th>causality</th><th>unit</th>"
            f"<th>range</th><th>description</th></tr>{rows}</table></body></html>")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html").write_text(text, encoding="utf-8")
    return folder


def build_one(name: str, out: Path) -> Path:
    """Build, complete and wrap one FMU; returns its path."""
    from pythonfmu.builder import FmuBuilder

    from elevator_sway.fmu.model_description import complete_fmu
    from elevator_sway.fmu.shim import wrap_binary
    from elevator_sway.fmu.slave import FAILED_FLAG

    cls = _slave_class(name)
    slave = cls(instance_name="build")
    project = [ROOT / "src" / "elevator_sway", FMU_SRC / "elevator_sway_fmu_boot.py", FMU_SRC / "requirements.txt"]
    with tempfile.TemporaryDirectory() as tmp:
        docs = documentation(name, cls, slave, Path(tmp) / "documentation")
        built = FmuBuilder.build_FMU(FMU_SRC / f"{name}.py", dest=Path(tmp) / "fmu", project_files=project,
                                     documentation_folder=docs, canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        target = out / f"{name}.fmu"
        out.mkdir(parents=True, exist_ok=True)
        Path(built).replace(target)
    failed_vr = list(slave.specs).index(FAILED_FLAG)
    with zipfile.ZipFile(target) as z:
        original = z.read(f"binaries/linux64/{name}.so")
    replace = wrap_binary(name, original, failed_vr)
    complete_fmu(target, slave.specs, replace=replace, starts=dict(slave.values.items()))
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "build"), help="output folder (default build/)")
    parser.add_argument("--native", action="store_true",
                        help="build the native FMUs (no Python needed to run them) into <out>/fmu-native")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="with --native: a model parameter to freeze at VALUE (repeatable)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.set and not args.native:
        parser.error("--set needs --native (the pythonfmu FMUs take their parameters at run time)")
    if args.native:
        return _native(out / "fmu-native", args.set)
    from elevator_sway.extras import EXIT_MISSING, missing_message

    try:
        import pythonfmu  # noqa: F401  (fail before any build, naming the extra)
    except ModuleNotFoundError as e:
        print(f"build_fmu.py: error: {missing_message(e.name, 'python build_fmu.py')}", file=sys.stderr)
        return EXIT_MISSING
    from elevator_sway.fmu.ssp import OPERATED_SSP, write_operated_ssp, write_ssps

    t0 = time.perf_counter()
    fmus = {}
    for name in FMUS:
        fmus[name] = build_one(name, out / "fmu")
        print(f"built {fmus[name]} ({fmus[name].stat().st_size / 1e3:.0f} kB)")
    ssps = write_ssps(out / "ssp", fmus)
    operated = write_operated_ssp(out / "ssp" / OPERATED_SSP, fmus)
    print(f"built {ssps[0]} ({ssps[0].stat().st_size / 1e3:.0f} kB, the default experiment), "
          f"{len(ssps) - 1} SSPs of the named experiments and {operated.name} (the four FMUs) beside it in "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


def _native(out: Path, sets: list[str]) -> int:
    """Build the native FMUs; a --set that is malformed or that the setup refuses fails with its message."""
    from elevator_sway.fmu.native import build_native
    from elevator_sway.parameters import ParameterError

    settings = {}
    for item in sets:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            print(f"build_fmu.py: error: --set {item!r}: expected NAME=VALUE", file=sys.stderr)
            return 2
        settings[name.strip()] = value.strip()
    t0 = time.perf_counter()
    try:
        paths = build_native(out, settings)
    except (ParameterError, ValueError) as e:
        print(f"build_fmu.py: error: {e}", file=sys.stderr)
        return 2
    for path in paths:
        with zipfile.ZipFile(path) as z:
            platforms = sorted({n.split("/")[1] for n in z.namelist() if n.startswith("binaries/")})
        print(f"built {path} ({path.stat().st_size / 1e3:.0f} kB; {', '.join(platforms)})")
    print(f"built {len(paths)} native FMUs in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
