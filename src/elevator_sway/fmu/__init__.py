"""FMI 2.0 co-simulation: the components behind the FMUs, the FMU plumbing, the fmpy master.

- :mod:`.components`         co-simulation components, FMI-free: the elevator (rope, car, shoes, rails),
                             the building (sine or fundamental-mode model), the drive (seven-stage run)
- :mod:`.slave`              the pythonfmu base class of the adapters in ``fmu_src/``: typed variables with
                             units and ranges, errors logged and returned (never raised into the host), full state
- :mod:`.model_description`  completes pythonfmu's modelDescription.xml (units, ranges, ModelStructure)
- :mod:`.shim`               the C shim in front of the pythonfmu binary (libpython for C/C++ hosts, fmi2Error)
- :mod:`.ssp`                the SSP 1.0 package of the three FMUs, and a safe reader of its parameter sets
- :mod:`.master`             the fmpy co-simulation master behind ``elevator-sway cosim``
- :mod:`.cli`                the ``elevator-sway cosim`` command
- :mod:`.ecos`, :mod:`.libcosim`  runners of the SSPs in Ecos and in libcosim, the C++ masters, with their checks

Nothing here imports pythonfmu or fmpy at module level except :mod:`.slave` (pythonfmu) and
:mod:`.master` (fmpy), so the library itself needs neither.
"""

from pathlib import Path as _Path

__all__ = ["default_fmu_dir"]


def default_fmu_dir() -> _Path:
    """``build/fmu`` of the source tree (where ``python build_fmu.py`` puts the FMUs), else ``./build/fmu``."""
    here = _Path(__file__).resolve().parents[3] / "build" / "fmu"
    return here if here.is_dir() else _Path("build/fmu")
