"""The PVTOL aircraft model (Fantoni, Lozano & Castillo 2002, eq. 1), normalized gravity.

State order, written once here: (x, y, theta, x_dot, y_dot, theta_dot); inputs (u1, u2) =
(thrust, rolling moment). Batches put the batch axis first and the state axis last.
"""

from .aircraft import Aircraft, aircraft_presets
from .coordinates import from_olfati_saber, to_olfati_saber, ubar1
from .dynamics import accelerations, field, vector_field
from .linearize import linearize
from .params import ANGLE_STATE, INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES, Params

__all__ = [
    "ANGLE_STATE",
    "Params",
    "STATE_NAMES",
    "INPUT_NAMES",
    "N_STATES",
    "N_INPUTS",
    "vector_field",
    "accelerations",
    "field",
    "to_olfati_saber",
    "from_olfati_saber",
    "ubar1",
    "linearize",
    "Aircraft",
    "aircraft_presets",
]
