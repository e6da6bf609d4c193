"""Controller blocks: pure functions of (t, measured signals, own state) -> commands.

No I/O and no FMU calls here.

- :mod:`.transform` -- the change of variables (5)-(9), (37)-(38) of Dixon, Jiang, Dawson (2000)
- :mod:`.gains`     -- :class:`DixonGains` and the gain condition (29)
- :mod:`.dixon`     -- :class:`DixonRegulator`, the oscillator-based kinematic regulator (13)-(17)
"""

from orchestrate.controllers.dixon.regulator import (
    DixonRegulator,
    MeasurementError,
    SetpointError,
    aligned_phase,
    delta_d,
    delta_d_rate_ratio,
    delta_d_rate_ratio_derivative,
    inv_delta_d_sq_integral,
    log_delta_d_sq,
    oscillator_rate,
    phase_increment,
)
from orchestrate.controllers.dixon.gains import DixonGains, GainError, GainWarning
from orchestrate.controllers.dixon.transform import from_zw, input_map, inverse_input_map, pose_error, to_zw

__all__ = [
    "DixonGains",
    "DixonRegulator",
    "GainError",
    "GainWarning",
    "MeasurementError",
    "SetpointError",
    "aligned_phase",
    "delta_d",
    "delta_d_rate_ratio",
    "delta_d_rate_ratio_derivative",
    "from_zw",
    "input_map",
    "inv_delta_d_sq_integral",
    "inverse_input_map",
    "log_delta_d_sq",
    "oscillator_rate",
    "phase_increment",
    "pose_error",
    "to_zw",
]
