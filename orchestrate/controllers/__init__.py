"""Controller blocks: pure functions of (t, measured signals, own state) -> commands.

No I/O and no FMU calls here.

- :mod:`.dixon` -- the paper's law: ``transform`` (5)-(9), (37)-(38); ``gains`` (29);
  ``law`` (the kernels of (13)-(16)); ``radius`` (17);
  ``regulator`` (:class:`DixonRegulator`, (13)-(17)); ``compiled`` (the same law as a C kernel)
- :mod:`.dynamic` -- torque-level backstepping (Remark 5), the motor model, the PI current loop,
  the cascade and voltage-level backstepping
- :mod:`.baselines` -- Aicardi, Canudas de Wit–Sørdalen, M'Closkey–Murray, Teel et al.
- :mod:`.laws` -- one public constructor per law (``dixon_regulator``, not ``dixon``: that is the sub-package;
  ``backstepping``, ``backstepping_current``, ``backstepping_voltage``, ``aicardi``, ``canudas_sordalen``, ``mcloskey_murray``, ``teel``, ``samson``)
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
from orchestrate.controllers.laws import (aicardi, backstepping, backstepping_current, backstepping_voltage,
                                          canudas_sordalen, dixon_regulator, mcloskey_murray, samson,
                                          teel)

__all__ = [
    "DixonGains",
    "DixonRegulator",
    "GainError",
    "GainWarning",
    "MeasurementError",
    "SetpointError",
    "aicardi",
    "aligned_phase",
    "backstepping",
    "backstepping_current",
    "backstepping_voltage",
    "canudas_sordalen",
    "dixon_regulator",
    "mcloskey_murray",
    "samson",
    "teel",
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
