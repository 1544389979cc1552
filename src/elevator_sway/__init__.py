"""elevator-sway: horizontal vibration of a high-speed elevator under building sway.

The coupled traction rope - car - roller guide shoe - guide rail model of
Wang et al. (Buildings 2025, 15, 3608), solved by the modified Zhai method.
The equations are in docs/model.md (cited as "MODEL.md §N" in the sources); one module per physical part:

- :mod:`.rope`     variable-length rope (xi transform, central differences)
- :mod:`.shoe`     roller guide force law (pre-load, lift-off, retainer plate)
- :mod:`.car`      rigid car (lateral + rotation)
- :mod:`.rail`     guide rails: Hermite beam on 69 brackets, modes, residual flexibility
- :mod:`.building` sway mode shape and roof-sway signals
- :mod:`.ground_motion` ground-acceleration records (PEER .AT2, CSV) and seeded Kanai-Tajimi synthetic motion
- :mod:`.profile`  seven-stage drive profile
- :mod:`.system`   assembly of the coupled equations
- :mod:`.zhai`     the integrator (knows nothing of elevators)
- :mod:`.solver`   compiled time stepping, breakpoint splitting, guards
- :mod:`.experiments`, :mod:`.simulate`, :mod:`.measures`, :mod:`.cli`
- :mod:`.linear`   linearised state-space models from the same assembly; :mod:`.resonance` maps
- :mod:`.sweep`    Dask parameter sweeps with a cache; :mod:`.ride` ISO 8041 / ISO 18738-1 ride measures
"""
from ._jitcache import ensure_fresh_cache

ensure_fresh_cache()

from .building import ModalSway, SineSway, TabulatedSway, mode_shape  # noqa: E402
from .experiments import Drive, ParkedDrive, Scenario, Sway, TabulatedDrive, experiment, experiment_names  # noqa: E402
from .linear import linearize, modal_analysis  # noqa: E402
from .parameters import ParameterError, Parameters, parameter_table  # noqa: E402
from .plant import plant  # noqa: E402
from .profile import Profile, ProfileError, stage_times  # noqa: E402
from .simulate import Result, simulate  # noqa: E402
from .solver import COLUMNS, DivergenceError, InputError  # noqa: E402

__version__ = "0.1.0"

__all__ = ["Parameters", "ParameterError", "parameter_table", "simulate", "Result", "Scenario", "ParkedDrive",
           "TabulatedDrive", "Sway", "Drive", "SineSway", "TabulatedSway", "ModalSway", "mode_shape", "Profile",
           "ProfileError", "stage_times", "experiment", "experiment_names", "COLUMNS", "DivergenceError",
           "InputError", "linearize", "modal_analysis", "plant", "__version__"]
